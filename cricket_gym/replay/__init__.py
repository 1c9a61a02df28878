"""Recording episodes and looking at them in 3D in a web browser.

- :mod:`.record`: :class:`RecordEpisode` (a Gymnasium wrapper) and :func:`record_episode`
  write an episode's per-step state to one compressed ``.npz``; :func:`load_recording`
  reads it back.
- :mod:`.viewer`: the 3D scene on viser (``cricket-gym replay FILE``, and the live view of
  ``render_mode="human", viewer="browser"``).
- :mod:`.urdf`: the URDF's collision shapes and joint frames.

viser (a maintained Python 3D viewer served to the browser, three.js in the page) is an
optional dependency, the ``replay`` extra; recording needs only NumPy and PyYAML.
"""

from __future__ import annotations

from .record import RecordEpisode, Recording, RecordingError, load_recording, record_episode

__all__ = ["RecordEpisode", "Recording", "RecordingError", "load_recording", "record_episode"]
