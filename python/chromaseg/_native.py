"""The last line of defence between Python and the native core (private).

Every public function validates its arguments before calling ``_core``; this
wrapper guarantees that if one ever slips through, the caller still gets a
documented exception: PyO3's argument-conversion errors (an int too large
for the native type, a wrong Python type) become
:class:`~chromaseg.errors.InvalidInputError` /
:class:`~chromaseg.errors.InvalidDtypeError` with PyO3's message, which
names the argument.
"""

from __future__ import annotations

import functools
from types import ModuleType
from typing import Any, Callable

from .errors import ChromasegError, InvalidDtypeError, InvalidInputError


def _guarded(f: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(f)
    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return f(*args, **kwargs)
        except ChromasegError:
            raise
        except OverflowError as e:
            raise InvalidInputError(f"{f.__name__}: a value is out of range for the native core ({e})") from None
        except TypeError as e:
            raise InvalidDtypeError(f"{f.__name__}: an argument has the wrong type ({e})") from None

    return call


def guard_native(module: ModuleType) -> None:
    """Wrap every public function of the extension module in place."""
    for name in dir(module):
        if name.startswith("__"):
            continue
        f = getattr(module, name)
        if callable(f) and type(f).__name__ == "builtin_function_or_method":
            setattr(module, name, _guarded(f))
