"""Label textures: each category's name in black on white, as PNG files MuJoCo loads (cached per process)."""

import os
import tempfile

from PIL import Image, ImageDraw, ImageFont

_DIR = None
VERSION = 2  # bump when the drawing changes: files are cached by name


def label_files(categories):
    """Writes (once per process) and returns ``{category: png path}``."""
    global _DIR
    if _DIR is None:
        _DIR = tempfile.mkdtemp(prefix="praxis-labels-")
    font = ImageFont.load_default(size=44)
    out = {}
    for name in sorted(categories):
        path = os.path.join(_DIR, f"{name}-v{VERSION}.png")
        if not os.path.exists(path):
            text = name.replace("_", " ")
            image = Image.new("RGB", (512, 128), (250, 250, 245))
            draw = ImageDraw.Draw(image)
            left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
            draw.text(((512 - (right - left)) / 2 - left, (128 - (bottom - top)) / 2 - top), text, fill=(20, 20, 20), font=font)
            # MuJoCo maps a 2D texture onto a box's +y face mirrored left to right: mirror it back.
            image.transpose(Image.Transpose.FLIP_LEFT_RIGHT).save(path)
        out[name] = path
    return out
