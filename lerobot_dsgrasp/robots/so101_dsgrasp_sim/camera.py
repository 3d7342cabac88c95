"""The simulated robot's rendered camera, and the headless OpenGL backend it needs.

Rendering cost on Mesa's llvmpipe (no GPU) is set by what is drawn: the Menagerie SO-101's
visual meshes are 348 k triangles, its collision primitives a few dozen boxes. By default the
camera draws the collision geometry (the jaw boxes, the pads, the cube, the table) without
multisampling or shadows, which renders 320x240 in about 1.5 ms; `camera_meshes: true` draws
the visual meshes instead (tens of ms a frame on a CPU). `benchmarks/bench_robot.py` prints
both on your machine.
"""

from __future__ import annotations

import ctypes
import logging
import os
import sys

import numpy as np

logger = logging.getLogger(__name__)

# Tried in order when MUJOCO_GL is not set: EGL (Mesa's EGL renders offscreen on llvmpipe,
# no display needed), then OSMesa (removed from Mesa 25.1).
GL_BACKENDS = (
    ("egl", ("libEGL.so.1", "libEGL.so")),
    ("osmesa", ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")),
)
# MuJoCo geom groups: 0 world (table, cube), 1 the pads, 2 the arm's visual meshes, 3 its
# collision primitives.
GROUPS_COLLISION = (1, 1, 0, 1, 0, 0)
GROUPS_MESHES = (1, 1, 1, 0, 0, 0)
ARM_GREY = (0.62, 0.62, 0.66, 1.0)


def choose_gl_backend() -> str | None:
    """Set MUJOCO_GL for headless rendering unless the user did: EGL where libEGL loads,
    else OSMesa. MuJoCo reads MUJOCO_GL once, when it is imported, so this runs at import of
    the simulated robot (before anything of this package imports mujoco); returns the backend
    in force (None: MuJoCo's own default, GLFW, which needs a display)."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen is not None or not sys.platform.startswith("linux"):
        return chosen
    if "mujoco" in sys.modules:
        return None  # too late: mujoco has chosen its backend already
    for backend, libs in GL_BACKENDS:
        for lib in libs:
            try:
                ctypes.CDLL(lib)
            except OSError:
                continue
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None


class SimCamera:
    """A rendered view of the scene.

    It exists from the robot's construction, because lerobot-record sizes its image writer
    threads from `len(robot.cameras)` before it connects the robot; the renderer (and mujoco)
    only comes with `connect(scene)`.
    """

    def __init__(
        self,
        width: int,
        height: int,
        camera_name: str | None,
        *,
        shadows: bool = False,
        meshes: bool = False,
        samples: int = 0,
    ):
        self.width, self.height = width, height
        self.camera_name = camera_name
        self.shadows, self.meshes, self.samples = shadows, meshes, samples
        self._renderer = None
        self._scene = None
        self._camera = None
        self._option = None

    @property
    def is_connected(self) -> bool:
        return self._renderer is not None

    def connect(self, scene) -> None:
        import mujoco

        model = scene.model  # the robot's own compiled model: visual settings are its own
        model.vis.quality.offsamples = self.samples
        if not self.meshes:
            # The collision primitives stand in for the arm: give them the arm's grey
            # instead of Menagerie's debugging red, so only the cube is red.
            arm = model.geom_group == 3
            model.geom_rgba[arm] = ARM_GREY
        model.vis.headlight.ambient[:] = (0.45, 0.45, 0.45)
        model.vis.headlight.diffuse[:] = (0.7, 0.7, 0.7)
        try:
            renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as e:  # mujoco raises several types when no GL context exists
            raise RuntimeError(
                "so101_dsgrasp_sim camera=true needs an OpenGL backend for MuJoCo rendering "
                f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}; install Mesa's EGL, e.g. "
                "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri, and set MUJOCO_GL=egl "
                f"before Python starts, or camera=false): {e}"
            ) from e
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        option = mujoco.MjvOption()
        option.geomgroup[:] = GROUPS_MESHES if self.meshes else GROUPS_COLLISION
        if self.camera_name is not None:
            self._camera = self.camera_name
        else:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = scene.grasp_center_pos
            cam.distance, cam.azimuth, cam.elevation = 0.35, 135.0, -25.0
            self._camera = cam
        self._scene, self._renderer, self._option = scene, renderer, option

    def read_latest(self) -> np.ndarray:
        self._renderer.update_scene(
            self._scene.data, camera=self._camera, scene_option=self._option
        )
        return self._renderer.render()  # a fresh array each call

    def disconnect(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = self._scene = self._camera = self._option = None
