"""The warning a barrier certificate raises when it brakes instead of certifying."""

from __future__ import annotations


class BarrierFailureWarning(RuntimeWarning):
    """A barrier certificate could not certify the input and commanded zero velocity.

    Raised at most once per certificate object; every event is still counted on the
    certificate (its ``failures`` attribute) and reported to the testbed.
    """
