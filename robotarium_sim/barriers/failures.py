"""The warning a barrier certificate raises when it brakes instead of certifying."""

from __future__ import annotations


class BarrierFailureWarning(UserWarning, RuntimeWarning):
    """A barrier certificate could not certify the input and commanded zero velocity.

    Raised on every failure with the same text per certificate name (``"<name>: QP failed.
    Commanding zero velocities."``, V2 rps's words), so Python's default filter shows it once
    per calling line and ``warnings.catch_warnings(record=True)`` sees each one. A
    ``UserWarning`` like the reference's (filters on that category catch it) and a
    ``RuntimeWarning``. Every event is also counted on the certificate (its ``failures``
    attribute) and reported, with its details, to the testbed.
    """
