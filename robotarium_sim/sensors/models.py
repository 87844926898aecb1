"""How each reference release formats and disturbs its sensor readings.

The physics decides what the sensors see; a :class:`SensorModel` decides what the script is
told: the obstacle layout the constructor takes, the distance sensors' noise mixture, units
and first value, and the quirks scripts of that release met. ``"v1"`` is v1.0.0 (8f00bdc),
``"v2"`` V2.0.0 (b23069e); :func:`dataclasses.replace` on a preset gives variants, e.g.
``replace(SENSOR_MODELS["v1"], distance_unit=1.0)`` for v1 readings in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class SensorModel:
    """What a release reports and how.

    Attributes
    ----------
    name : str
    obstacle_layout : {"columns", "rows"}
        How one obstacle of the ``(M, 2, 2)`` array is written: ``"columns"`` (v1)
        ``[[x1, x2], [y1, y2]]``, ``"rows"`` (V2) ``[[x1, y1], [x2, y2]]``.
    distance_mixture : {"single_draw", "two_draws"}
        v1 draws one uniform number per reading to pick dropout, outlier or nominal and clips
        the Gaussian error at 3 sigma; V2 draws for dropout, then for outlier, and does not
        clip the error.
    distance_unit : float
        Metres per unit of a reading. v1.0.0 reports the fraction of its 1.2 m ray (its
        intersection parameter), so its unit is 1.2 m; V2 reports metres.
    initial_distance : float
        What :meth:`get_distances` returns before the first step and with the sensors off:
        ``-1`` (v1) or NaN (V2).
    endpoints_from_pose : bool
        V2 measures from sensors mounted on the collider's centre but places the reported
        end points from sensors mounted on the pose point (``collider_offset`` behind).
    magnetometer : bool
        False reproduces v1.0.0, whose magnetometer readings stay zero (its simulation
        computes them and drops the result).
    global_stream : bool
        Without a seed, draw the noise from numpy's global state in the release's order, as
        V2 does at every step (distance readings, then encoders, accelerometer, gyro,
        magnetometer, orientation): a script's own ``np.random`` draws then see the
        reference's stream. v1.0.0 also draws from the global state, with other calls; that
        order is not reproduced, so v1 keeps a Generator of its own.
    """

    name: str
    obstacle_layout: Literal["columns", "rows"]
    distance_mixture: Literal["single_draw", "two_draws"]
    distance_unit: float
    initial_distance: float
    endpoints_from_pose: bool
    magnetometer: bool
    global_stream: bool = False


#: The presets by release.
SENSOR_MODELS: dict[str, SensorModel] = {
    "v1": SensorModel(
        name="v1",
        obstacle_layout="columns",
        distance_mixture="single_draw",
        distance_unit=1.2,
        initial_distance=-1.0,
        endpoints_from_pose=False,
        magnetometer=False,
        global_stream=False,
    ),
    "v2": SensorModel(
        name="v2",
        obstacle_layout="rows",
        distance_mixture="two_draws",
        distance_unit=1.0,
        initial_distance=math.nan,
        endpoints_from_pose=True,
        magnetometer=True,
        global_stream=True,
    ),
}


def sensor_model(model: str | SensorModel) -> SensorModel:
    """The :class:`SensorModel` named ``model`` (a model is returned as it is).

    Raises
    ------
    TypeError
        If ``model`` is neither a string nor a :class:`SensorModel`.
    ValueError
        If no preset has that name, or a model's fields are out of range.
    """
    if isinstance(model, str):
        try:
            return SENSOR_MODELS[model]
        except KeyError:
            raise ValueError(
                f"sensor_model {model!r} is not known; valid names: {', '.join(SENSOR_MODELS)}"
            ) from None
    if not isinstance(model, SensorModel):
        raise TypeError(f"sensor_model must be a name or a SensorModel, got {type(model).__name__}")
    if model.obstacle_layout not in ("columns", "rows"):
        raise ValueError(
            f"sensor_model.obstacle_layout must be 'columns' or 'rows', "
            f"got {model.obstacle_layout!r}"
        )
    if model.distance_mixture not in ("single_draw", "two_draws"):
        raise ValueError(
            f"sensor_model.distance_mixture must be 'single_draw' or 'two_draws', "
            f"got {model.distance_mixture!r}"
        )
    if not (math.isfinite(model.distance_unit) and model.distance_unit > 0):
        raise ValueError(
            f"sensor_model.distance_unit must be a positive length, got {model.distance_unit}"
        )
    return model
