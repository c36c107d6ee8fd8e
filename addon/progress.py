"""The executor's progress as Blender's progress indicator (the window manager's; no-ops headless)."""

from __future__ import annotations

import bpy


class Progress:
    """The executor's progress callback as Blender's progress indicator (no-ops headless)."""

    def __init__(self, context):
        self.window_manager = (context or bpy.context).window_manager

    def __enter__(self):
        self.window_manager.progress_begin(0, 1)
        return self

    def update(self, done: int, total: int, node_id: str) -> None:
        self.window_manager.progress_update(done / max(total, 1))

    def __exit__(self, *exc):
        self.window_manager.progress_end()
