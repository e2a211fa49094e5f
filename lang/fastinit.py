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
"""

from __future__ import annotations

import dataclasses
from typing import TypeVar

__all__ = ["fast_init"]

T = TypeVar("T", bound=type)

_MISSING = object()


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
