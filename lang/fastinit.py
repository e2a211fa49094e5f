"""A faster ``__init__`` for frozen dataclasses.

The ``__init__`` that ``@dataclass(frozen=True)`` writes calls ``object.__setattr__`` once
per field (a frozen class refuses plain assignment); building a 5-field ``Span`` that way
costs about twice what one assignment of the instance's whole ``__dict__`` does. The
front end builds thousands of spans, tree nodes and IR symbols per library pass, so
:func:`fast_init` replaces the generated ``__init__`` by one with the same signature
(positional fields, defaults, default factories, keyword-only fields) that sets the
instance dict in one call. Equality, hashing, ordering, ``repr`` and immutability are the
dataclass's, unchanged. Classes that are not frozen (their plain stores are fast
already: measured, the one dict is slower there), with ``__post_init__``, ``InitVar``
fields or slots are returned as they are.

:func:`makers` goes one step further for the hottest constructions (the parser's nodes,
lowering's tree, flattening's symbols): a plain function that makes an instance without
calling the class. In CPython 3.11 calling a class runs ``type.__call__``, which calls
``__new__`` and then ``__init__`` through a generic slot that packs keyword arguments
into a dict: about half the cost of a small node. The maker's instance is the one
``__init__`` makes (the same fields, defaults and factories, the same attribute order),
built as the generated ``__init__`` would build it: plain stores for a plain dataclass,
the one ``__dict__`` for a frozen one.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, TypeVar

__all__ = ["fast_init", "makers"]

T = TypeVar("T", bound=type)

_MISSING = object()


def _eligible(cls: type) -> bool:
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.init or hasattr(cls, "__post_init__") or "__slots__" in cls.__dict__:
        return False
    return not any(f._field_type is dataclasses._FIELD_INITVAR for f in cls.__dataclass_fields__.values())


def makers(*classes: type) -> tuple[Callable[..., Any], ...]:
    """Per class, a function of its init fields, positional in field order (keyword-only
    fields too, after the others) and with the same defaults, that returns what
    ``cls(...)`` returns, without the class call. The functions are compiled together
    (one ``exec``: import time). A class :func:`fast_init` would leave alone (slots,
    ``__post_init__``, ``InitVar``) gets the class itself."""
    ns: dict[str, object] = {"_new": object.__new__, "_set": object.__setattr__, "_MISSING": _MISSING}
    src: list[str] = []
    for i, cls in enumerate(classes):
        if not _eligible(cls):
            continue
        ns[f"_cls{i}"] = cls
        params: list[str] = []
        kw_params: list[str] = []
        items: list[tuple[str, str]] = []
        for f in dataclasses.fields(cls):
            name = f.name
            if f.default is not dataclasses.MISSING:
                ns[f"_d{i}_{name}"] = f.default
                param, value, fixed = f"{name}=_d{i}_{name}", name, f"_d{i}_{name}"
            elif f.default_factory is not dataclasses.MISSING:
                ns[f"_f{i}_{name}"] = f.default_factory
                param, value, fixed = f"{name}=_MISSING", f"_f{i}_{name}() if {name} is _MISSING else {name}", f"_f{i}_{name}()"
            else:
                param, value, fixed = name, name, None
            if not f.init:
                if fixed is not None:
                    items.append((name, fixed))
                continue
            (kw_params if f.kw_only else params).append(param)
            items.append((name, value))
        body = [f"    o = _new(_cls{i})"]
        if cls.__dataclass_params__.frozen:
            body.append(f"    _set(o, '__dict__', {{{', '.join(f'{n!r}: {v}' for n, v in items)}}})")
        else:
            body += [f"    o.{n} = {v}" for n, v in items]
        src.append(f"def _make{i}({', '.join(params + kw_params)}):\n" + "\n".join(body) + "\n    return o\n")
    exec("\n".join(src), ns)
    out = []
    for i, cls in enumerate(classes):
        fn = ns.get(f"_make{i}", cls)
        if fn is not cls:
            fn.__name__ = fn.__qualname__ = f"make_{cls.__name__}"  # type: ignore[union-attr]
            fn.__doc__ = f"``{cls.__qualname__}(...)`` without the class call (laban.lang.fastinit.makers)."
        out.append(fn)
    return tuple(out)


def fast_init(cls: T) -> T:
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or not params.init or hasattr(cls, "__post_init__") \
            or "__slots__" in cls.__dict__:
        return cls
    if any(f._field_type is dataclasses._FIELD_INITVAR for f in cls.__dataclass_fields__.values()):
        return cls
    ns: dict[str, object] = {"_set": object.__setattr__, "_MISSING": _MISSING}
    positional: list[str] = []
    keyword: list[str] = []
    items: list[str] = []
    for f in dataclasses.fields(cls):
        name = f.name
        if f.default is not dataclasses.MISSING:
            ns[f"_d_{name}"] = f.default
            param, value = f"{name}=_d_{name}", name
            fixed = f"_d_{name}"
        elif f.default_factory is not dataclasses.MISSING:
            ns[f"_f_{name}"] = f.default_factory
            param, value = f"{name}=_MISSING", f"_f_{name}() if {name} is _MISSING else {name}"
            fixed = f"_f_{name}()"
        else:
            param, value, fixed = name, name, None
        if not f.init:
            if fixed is not None:
                items.append(f"{name!r}: {fixed}")
            continue
        (keyword if f.kw_only else positional).append(param)
        items.append(f"{name!r}: {value}")
    sig = ", ".join(["self", *positional, *(["*", *keyword] if keyword else [])])
    src = f"def __init__({sig}):\n    _set(self, '__dict__', {{{', '.join(items)}}})\n"
    exec(src, ns)
    init = ns["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__doc__ = cls.__init__.__doc__
    cls.__init__ = init
    return cls
