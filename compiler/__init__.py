"""AST -> IR lowering and the IR passes (resolve, repeat, mirror, variation, flatten,
retime, timing, validate)."""
