"""Label textures: each category's name in black on white, as PNG files MuJoCo loads (cached per process)."""

import os
import tempfile

from PIL import Image, ImageDraw, ImageFont

_DIR = None


def label_files(categories):
    """Writes (once per process) and returns ``{category: png path}``."""
    global _DIR
    if _DIR is None:
        _DIR = tempfile.mkdtemp(prefix="praxis-labels-")
    font = ImageFont.load_default(size=44)
    out = {}
    for name in sorted(categories):
        path = os.path.join(_DIR, f"{name}.png")
        if not os.path.exists(path):
            text = name.replace("_", " ")
            image = Image.new("RGB", (512, 128), (250, 250, 245))
            draw = ImageDraw.Draw(image)
            left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
            draw.text(((512 - (right - left)) / 2 - left, (128 - (bottom - top)) / 2 - top), text, fill=(20, 20, 20), font=font)
            # MuJoCo's 2D texture origin is bottom-left: flip so the text reads the right way up.
            image.transpose(Image.Transpose.FLIP_TOP_BOTTOM).save(path)
        out[name] = path
    return out
