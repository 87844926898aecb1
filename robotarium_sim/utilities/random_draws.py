"""Where the rps helpers draw their random numbers from.

The reference simulator draws from numpy's global legacy state (``np.random.rand``,
``np.random.randint``, ...), so a script that calls ``np.random.seed(s)`` gets the same initial
poses and graphs every run. The rps helpers here keep that default, drawing the same numbers in
the same order as the reference, and take an ``rng`` keyword as the opt-in alternative: an
integer seed or a :class:`numpy.random.Generator`, which leaves the global state alone.
"""

from __future__ import annotations

import numbers
from typing import Any, Protocol

import numpy as np

#: What an ``rng`` keyword accepts: ``None`` (numpy's global state, as the reference), an integer
#: seed, a :class:`numpy.random.Generator` or a legacy :class:`numpy.random.RandomState`.
RandomLike = int | np.random.Generator | np.random.RandomState | None


class RandomSource(Protocol):
    """The legacy-style draws the rps helpers use (the API of :class:`numpy.random.RandomState`)."""

    def random_sample(self, size: int | tuple[int, ...] | None = None) -> Any: ...

    def randint(self, low: int, high: int | None = None, size: Any = None) -> Any: ...

    def permutation(self, x: Any) -> np.ndarray: ...

    def shuffle(self, x: Any) -> None: ...

    def uniform(self, low: float = 0.0, high: float = 1.0, size: Any = None) -> Any: ...

    def choice(self, a: Any, size: Any = None, replace: bool = True) -> Any: ...


class GeneratorSource:
    """A :class:`numpy.random.Generator` behind the :class:`RandomSource` method names."""

    def __init__(self, generator: np.random.Generator) -> None:
        self.generator = generator

    def random_sample(self, size: int | tuple[int, ...] | None = None) -> Any:
        return self.generator.random(size)

    def randint(self, low: int, high: int | None = None, size: Any = None) -> Any:
        return self.generator.integers(low, high, size=size)

    def permutation(self, x: Any) -> np.ndarray:
        return self.generator.permutation(x)

    def shuffle(self, x: Any) -> None:
        self.generator.shuffle(x)

    def uniform(self, low: float = 0.0, high: float = 1.0, size: Any = None) -> Any:
        return self.generator.uniform(low, high, size)

    def choice(self, a: Any, size: Any = None, replace: bool = True) -> Any:
        return self.generator.choice(a, size=size, replace=replace)


def random_source(rng: RandomLike | RandomSource, name: str = "rng") -> RandomSource:
    """The source of draws for an ``rng`` argument.

    Parameters
    ----------
    rng : None, int, numpy.random.Generator or numpy.random.RandomState
        ``None`` draws from numpy's global state (``np.random.seed`` makes it reproducible, as in
        the reference); an integer seeds a fresh :class:`numpy.random.Generator`; a Generator or
        RandomState is drawn from directly (so is a source this function returned, which lets
        one helper hand its source on to another).
    name : str
        Argument name for error messages.

    Raises
    ------
    TypeError
        ``rng`` is none of the above.
    ValueError
        A negative seed.
    """
    if rng is None or rng is np.random:
        # The module-level functions are the global RandomState's bound methods.
        return np.random  # type: ignore[return-value]
    if isinstance(rng, (np.random.RandomState, GeneratorSource)):
        return rng  # type: ignore[return-value]
    if isinstance(rng, np.random.Generator):
        return GeneratorSource(rng)
    if isinstance(rng, numbers.Integral) and not isinstance(rng, bool):
        if rng < 0:
            raise ValueError(f"{name} seed must be non-negative; got {rng}")
        return GeneratorSource(np.random.default_rng(int(rng)))
    raise TypeError(
        f"{name} must be None, a non-negative int seed, a numpy.random.Generator or a "
        f"numpy.random.RandomState; got {type(rng).__name__}"
    )
