"""The one exception type k2gen raises for a bad spec, calibration or option."""

from __future__ import annotations


class K2GenError(ValueError):
    """A value given to k2gen is outside what it accepts.

    Parameters
    ----------
    field : str
        Name of the offending field, as the user wrote it (``"gamma"``, ``"u_dz_ma"``).
    allowed : str
        The allowed range or set, in words (``"0 < gamma <= 1"``).
    got : object
        The value that was given.

    Examples
    --------
    >>> str(K2GenError("gamma", "0 < gamma <= 1", 3.0))
    'gamma = 3.0 is invalid: allowed 0 < gamma <= 1'

    """

    def __init__(self, field: str, allowed: str, got: object) -> None:
        self.field = field
        self.allowed = allowed
        self.got = got
        super().__init__(f"{field} = {got!r} is invalid: allowed {allowed}")

    def within(self, prefix: str) -> K2GenError:
        """The same error with its field named inside ``prefix`` (an option, a file).

        Examples
        --------
        >>> str(K2GenError("seed", "an integer", -1).within("--plant "))
        '--plant seed = -1 is invalid: allowed an integer'

        """
        return type(self)(f"{prefix}{self.field}", self.allowed, self.got)

    def __reduce__(self) -> tuple[type, tuple[str, str, object]]:
        """Pickle by the three fields (a Dask or multiprocessing worker sends it back).

        Without it the default pickle would call ``__init__`` with the message alone, which
        fails in the receiving process and loses the error.
        """
        return type(self), (self.field, self.allowed, self.got)


class RefusedFitError(K2GenError):
    """A fit that ran but cannot be trusted (``k2gen identify`` exits 3, not 2).

    Examples
    --------
    >>> isinstance(RefusedFitError("region[0] time constant", "<= 1 s", 5.0), K2GenError)
    True

    """
