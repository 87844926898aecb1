"""Marker and font sizes in metres of a Robotarium's axes, and the figure of a Robotarium
(classic and V2.0.0 attribute names); re-exported by :mod:`robotarium_sim.utilities.misc`."""

from __future__ import annotations

from typing import Any

from robotarium_sim import validation


def _attribute(instance: Any, names: tuple[str, ...], needs: str) -> Any:
    """The first of ``instance``'s attributes ``names`` that has an attribute ``needs``."""
    for name in names:
        value = getattr(instance, name, None)
        if value is not None and hasattr(value, needs):
            return value
    return None


def figure_of(robotarium_instance: Any) -> Any:
    """The matplotlib figure of a Robotarium: V2.0.0's ``_fig``, the classic ``figure``, or the
    figure of its axes (``_axes_handle`` or ``axes``); ``ValueError`` if it has none."""
    figure = _attribute(robotarium_instance, ("_fig", "figure"), "dpi")
    if figure is None:
        axes = _attribute(robotarium_instance, ("_axes_handle", "axes"), "get_window_extent")
        figure = getattr(axes, "figure", None)
    if figure is None:
        raise ValueError(
            "robotarium_instance must have a matplotlib figure as '_fig' or 'figure' "
            "(or axes as '_axes_handle' or 'axes')"
        )
    return figure


def _points_per_meter(robotarium_instance: Any, axis: int) -> float:
    """Typographic points per metre of data along x (``axis=0``) or y (``axis=1``)."""
    # The classic Robotarium keeps its axes in ``axes``, the V2.0.0 one in ``_axes_handle``.
    axes = _attribute(robotarium_instance, ("axes", "_axes_handle"), "get_window_extent")
    if axes is None:
        raise ValueError(
            "robotarium_instance must have a matplotlib axes as 'axes' or '_axes_handle'"
        )
    figure = _attribute(robotarium_instance, ("figure", "_fig"), "dpi") or axes.figure
    # An equal-aspect axes only takes its final box at draw time; settle it now.
    axes.apply_aspect()
    box = axes.get_window_extent()
    low, high = axes.get_xlim() if axis == 0 else axes.get_ylim()
    span = abs(high - low)
    if span == 0:
        raise ValueError("robotarium_instance.axes has a zero-length data range")
    pixels = box.width if axis == 0 else box.height
    return pixels / span * 72.0 / figure.dpi


def determine_marker_size(robotarium_instance: Any, marker_size_meters: float) -> float:
    """Scatter marker size (area, points²) whose diameter spans ``marker_size_meters`` on the axes.

    Parameters
    ----------
    robotarium_instance : object
        Anything with a matplotlib axes as ``axes`` (classic) or ``_axes_handle`` (V2.0.0), and
        optionally its figure as ``figure`` or ``_fig`` (a ``Robotarium``).
    marker_size_meters : float
        Wanted marker diameter in data units (metres).

    Returns
    -------
    float
        Value for ``Axes.scatter(..., s=...)``: the square of the diameter in points, as the
        reference returns it (marker sizes are areas).
    """
    size = validation.real("marker_size_meters", marker_size_meters, nonnegative=True)
    return (size * _points_per_meter(robotarium_instance, 0)) ** 2


def determine_font_size(robotarium_instance: Any, font_height_meters: float) -> float:
    """Font size (points) whose height spans ``font_height_meters`` of the axes' y range.

    Parameters
    ----------
    robotarium_instance : object
        Anything with a matplotlib axes as ``axes`` (classic) or ``_axes_handle`` (V2.0.0), and
        optionally its figure as ``figure`` or ``_fig`` (a ``Robotarium``).
    font_height_meters : float
        Wanted text height in data units (metres).

    Returns
    -------
    float
        Font size in points (not squared).
    """
    height = validation.real("font_height_meters", font_height_meters, nonnegative=True)
    return height * _points_per_meter(robotarium_instance, 1)
