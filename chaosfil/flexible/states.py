"""Moved: the supplement's five video cases are paper-specific and live in
:mod:`chaosfil.reproduce.video_cases`. This module re-exports them, with a
``DeprecationWarning``, so that old imports keep working.
"""

from __future__ import annotations

import warnings

from chaosfil.reproduce.video_cases import VIDEO_CASES, VideoCase, run_video_cases

__all__ = ["VIDEO_CASES", "VideoCase", "run_video_cases"]

warnings.warn(
    "chaosfil.flexible.states moved to chaosfil.reproduce.video_cases; import "
    "VIDEO_CASES, VideoCase and run_video_cases from there",
    DeprecationWarning,
    stacklevel=2,
)
