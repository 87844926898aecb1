"""Offline videos of a run, headless and without a GPU: MP4 (H.264, yuv420p) via imageio-ffmpeg,
whose bundled ffmpeg binary means no system ffmpeg is needed.

- `write_topdown_video` (`topdown`): the arena from above, drawn by matplotlib's Agg canvas:
  density background, cells of the current positions (filled from a coarse label grid
  recomputed every frame, outlined exactly for up to 20 robots), robots with heading arrows,
  numbers and trails. One figure is reused and only what moves is drawn again (`frames`).
- `write_response_video` (`response`): a response run from above: stations, events from their
  appearance until they are reached, each trip's path and capture circle, a highlighted event
  with the straight line of the d/v model and its predicted and measured times.
- `write_camera_video` (`camera`): a 3-D view of a PyBullet scene in a private ``DIRECT``
  client (arena, robots with heading arrows, the density on the floor), rendered through
  Mesa's off-screen OpenGL (`osmesa`, `gl_scene`: every body's visual shapes, lit, smoothed,
  the cells' boundaries on the floor), PyBullet's EGL plugin (`egl`, tried in a child process
  first because the plugin ends the process when EGL is missing) or its TinyRenderer.
- `write_compare_video` (`compare`): the controllers side by side from the common start on
  one clock, from above, with the cost so far.

The other modules: `encoding` (the MP4 writer), `checks` (the writers' argument checks),
`meshes` (triangle meshes of PyBullet's visual shapes).
Every writer goes to a temporary name beside ``path`` and renames it when the video is complete.

The names below are re-exported from the modules that hold them; a module-level setting (e.g.
``response.RESPONSE_MAX_FRAMES``) is read where it is defined, so change or patch it there.
"""

from __future__ import annotations

from robotarium_experiments.video.camera import (
    CAMERA_SIZE,
    RENDERER_CHOICES,
    RENDERERS,
    CameraScene,
    CameraVideo,
    annotate_frame,
    base_placement,
    camera_matrices,
    cell_lines,
    floor_image,
    open_camera_scene,
    project,
    write_camera_video,
)
from robotarium_experiments.video.compare import (
    PANEL_SIZE,
    CompareFrames,
    CompareRun,
    write_compare_video,
)
from robotarium_experiments.video.egl import egl_info, egl_status
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.frames import (
    TOPDOWN_SIZE,
    TRAIL_POINTS,
    ArenaFrames,
    headings_from_motion,
    label_font,
    trail_indices,
    trail_polylines,
)
from robotarium_experiments.video.gl_scene import GLSceneRenderer
from robotarium_experiments.video.osmesa import (
    OSMesaContext,
    OSMesaUnavailable,
    osmesa_info,
    osmesa_status,
)
from robotarium_experiments.video.response import (
    ABANDONED_COLOR,
    EVENT_COLOR,
    HIGHLIGHT_COLOR,
    HIGHLIGHT_LEAD,
    HIGHLIGHT_TAIL,
    RESPONSE_MAX_FRAMES,
    ResponseFrames,
    capture_radius_of,
    event_steps,
    response_steps,
    write_response_video,
)
from robotarium_experiments.video.topdown import (
    EXACT_OUTLINE_ROBOTS,
    TOPDOWN_RESOLUTION,
    TopDownFrames,
    grid_outline_segments,
    write_topdown_video,
)

__all__ = [
    "ABANDONED_COLOR",
    "CAMERA_SIZE",
    "EVENT_COLOR",
    "EXACT_OUTLINE_ROBOTS",
    "HIGHLIGHT_COLOR",
    "HIGHLIGHT_LEAD",
    "HIGHLIGHT_TAIL",
    "PANEL_SIZE",
    "RENDERERS",
    "RENDERER_CHOICES",
    "RESPONSE_MAX_FRAMES",
    "TOPDOWN_RESOLUTION",
    "TOPDOWN_SIZE",
    "TRAIL_POINTS",
    "ArenaFrames",
    "CameraScene",
    "CameraVideo",
    "CompareFrames",
    "CompareRun",
    "GLSceneRenderer",
    "OSMesaContext",
    "OSMesaUnavailable",
    "ResponseFrames",
    "TopDownFrames",
    "annotate_frame",
    "base_placement",
    "camera_matrices",
    "capture_radius_of",
    "cell_lines",
    "egl_info",
    "egl_status",
    "event_steps",
    "floor_image",
    "grid_outline_segments",
    "headings_from_motion",
    "label_font",
    "mp4_writer",
    "open_camera_scene",
    "osmesa_info",
    "osmesa_status",
    "project",
    "response_steps",
    "trail_indices",
    "trail_polylines",
    "write_camera_video",
    "write_compare_video",
    "write_response_video",
    "write_topdown_video",
]
