"""What a baked level map is painted with in the Image Editor's paint mode: a palette of the levels' colours (a click on
a swatch paints that level) and a hard-edged brush, so that a stroke paints one level and no blend of two.

Blender 4.3 and later keep brushes as assets and a distribution's Blender may ship none (Debian's 4.3.2 has no
Essentials library: its paint mode has no brush at all); the brush is therefore marked as an asset of the file, which
the brush selector offers.
"""

from __future__ import annotations

import bpy
import numpy as np

#: The palette and the brush (one of each, shared by every baked level map: the colours are the same).
PALETTE = BRUSH = "Mixed Media Levels"
#: The falloff preset's property: Blender 5.0 renamed it.
FALLOFF_PRESETS = ("curve_distance_falloff_preset", "curve_preset")


def level_palette(colors: np.ndarray):
    """The palette holding ``colors`` (one per level, low detail first), made the image paint mode's palette."""
    palette = bpy.data.palettes.get(PALETTE) or bpy.data.palettes.new(PALETTE)
    while len(palette.colors) > len(colors):
        palette.colors.remove(palette.colors[-1])
    while len(palette.colors) < len(colors):
        palette.colors.new()
    for swatch, color in zip(palette.colors, colors):
        swatch.color = tuple(float(c) for c in color)
    bpy.context.scene.tool_settings.image_paint.palette = palette
    return palette


def level_brush():
    """The hard-edged, fully opaque texture-paint brush for level maps (an asset of the file where brushes are assets)."""
    brush = bpy.data.brushes.get(BRUSH) or bpy.data.brushes.new(BRUSH, mode="TEXTURE_PAINT")
    brush.strength = 1.0
    brush.blend = "MIX"
    for name in FALLOFF_PRESETS:
        if hasattr(brush, name):
            setattr(brush, name, "CONSTANT")
            break
    if brush.asset_data is None:
        brush.asset_mark()
    brush.use_fake_user = True
    return brush
