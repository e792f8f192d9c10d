"""The browser animation of the bending arm (meshcat): live on a local server, or one offline HTML page.

:func:`animation_data` takes what is drawn from a result, :func:`write_html` writes the page,
:func:`serve` runs the live server; :func:`build_animation` draws into any meshcat visualizer.
"""

from flexpin.viz.animation import DEFAULT_PORT, build_animation, page_html, serve, write_html
from flexpin.viz.data import AnimationData, LinkDeformation, animation_data, check_playback
from flexpin.viz.visuals import DroppedReferenceWarning, MissingMeshWarning, load_visual_model

__all__ = [
    "DEFAULT_PORT",
    "AnimationData",
    "DroppedReferenceWarning",
    "LinkDeformation",
    "MissingMeshWarning",
    "animation_data",
    "build_animation",
    "check_playback",
    "load_visual_model",
    "serve",
    "write_html",
    "page_html",
]
