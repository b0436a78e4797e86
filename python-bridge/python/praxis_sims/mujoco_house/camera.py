"""OffscreenCamera: MuJoCo's offscreen rendering as the house env needs it, with nothing made twice.

`mujoco.Renderer` makes a GL context per model and, for segmentation, converts the whole frame to 32-bit ids and
then to (id, type) pairs in Python on every call. Here the GL context is made once for the env's life (MuJoCo's
EGL context works only on the thread that made it, which is the env's own thread), each reset only makes the
model's MjrContext and scene, one scene update serves both passes, pixels are read into buffers kept across
steps, and the segmentation is turned straight into object indices through a table of the scene's few geoms. The
frames and object maps are byte for byte those of `mujoco.Renderer` (tests/python_bridge.rs and the env's
recordings pin them).
"""

import mujoco
import numpy as np
from mujoco import gl_context

# mujoco.Renderer's own settings, so the frames do not change.
FONT_SCALE = mujoco.mjtFontScale.mjFONTSCALE_150.value
GEOM = int(mujoco.mjtObj.mjOBJ_GEOM)


class OffscreenCamera:
    """Renders one model's scene from a free camera: the RGB frame, and on request which object each pixel shows."""

    def __init__(self, width, height):
        self.width, self.height = width, height
        self.gl = gl_context.GLContext(width, height)
        self.gl.make_current()
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.raw = np.empty((height, width, 3), dtype=np.uint8)
        self.model = self.context = self.scene = None

    def load(self, model):
        """Makes `model`'s render context (its textures and meshes on the GPU) and scene, freeing the last's."""
        self.gl.make_current()
        if self.context is not None:
            self.context.free()
        self.model = model
        self.context = mujoco.MjrContext(model, FONT_SCALE)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.context)
        # Room for every geom of the model and MuJoCo's decorations; 10,000 (mujoco.Renderer's) costs 20 ms a reset.
        self.scene = mujoco.MjvScene(model=model, maxgeom=max(1000, 4 * model.ngeom))

    def update(self, data, camera, options):
        """Takes the physics state into the scene; both renders below draw it."""
        mujoco.mjv_updateScene(self.model, data, options, None, camera, mujoco.mjtCatBit.mjCAT_ALL.value, self.scene)

    def rgb(self):
        """The frame as a new (height, width, 3) uint8 array, top row first."""
        self.gl.make_current()
        mujoco.mjr_render(self.rect, self.scene, self.context)
        mujoco.mjr_readPixels(self.raw, None, self.rect, self.context)
        return self.raw[::-1].copy()  # GL's rows are bottom first

    def objects(self, geom_to_object):
        """The object index each pixel shows, -1 where none, as a (height, width) array of `geom_to_object`'s
        dtype, top row first.
        `geom_to_object` maps a model geom id to its object's index (its last entry, -1, stands for no geom)."""
        self.gl.make_current()
        flags = self.scene.flags
        saved = flags.copy()
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            mujoco.mjr_render(self.rect, self.scene, self.context)
            mujoco.mjr_readPixels(self.raw, None, self.rect, self.context)
        finally:
            np.copyto(flags, saved)
        # Each pixel's colour is its scene geom's segid + 1 (0: background), little-endian over the channels.
        n = self.scene.ngeom
        table = np.full(max(n + 1, 256), -1, dtype=geom_to_object.dtype)
        for g in self.scene.geoms[:n]:
            if g.segid != -1 and g.objtype == GEOM:
                table[g.segid + 1] = geom_to_object[g.objid]
        raw = self.raw[::-1]
        ids = raw[:, :, 0].astype(np.intp)
        if n + 1 > 255:  # more geoms than one channel holds: the other channels carry the high bytes
            ids |= raw[:, :, 1].astype(np.intp) << 8
            ids |= raw[:, :, 2].astype(np.intp) << 16
            if table.size <= ids.max():
                table = np.concatenate([table, np.full(int(ids.max()) + 1 - table.size, -1, dtype=table.dtype)])
        return np.take(table, ids)

    def close(self):
        if self.context is not None:
            self.gl.make_current()
            self.context.free()
            self.context = None
        if self.gl is not None:
            self.gl.free()
            self.gl = None
