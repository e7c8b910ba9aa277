"""The world's side of the drone camera: frames of MuJoCo's `drone_cam` over a local socket.

One client, `spibot.hardware.sitl_camera.SitlCamera` in the drone program, on a Unix stream
socket in Linux's abstract namespace. It says the size and rate it wants, then `on` / `off`
as its detector needs frames; while on, at each control tick where a frame is due at that rate
of simulated time (`after_tick(t)`, after the physics step) the world copies the state of the
tick (qpos, mocap poses) and a render thread draws it and sends it, stamped with the tick's sim
time (wire format in `spibot.hardware.sitl_camera`). The thread has its own GL context and its
own MjData (MuJoCo releases the GIL while it renders), so the world keeps stepping and serving
the devices meanwhile: a 30-90 ms software render no longer stalls a winch read. Lock-step
waits for the previous frame before handing over the next (every due frame is drawn, the
same ones in every run); paced drops the older of two waiting frames (`skipped`). Rendering
uses the same coarse-terrain render copy as `spibot mission --perception camera`
(`spibot.sim.drone_camera.render_model`), compiled at start-up.

For each frame handed to the renderer the world keeps the ground truth at its capture time
(`truth`: [t, x, y, yaw], the target in the robot frame, as `spibot mission` compares its
detections with, `spibot.experiments.mission.perception.truth_relative`); world.json carries
it, and the SITL report scores the poses the drone program sent against it.
"""

from __future__ import annotations

import json
import math
import secrets
import socket
import threading
import time

import mujoco
import numpy as np

from spibot.experiments.mission.perception import CameraPerceptionConfig, truth_relative
from spibot.hardware.sitl_camera import FRAME_HEADER, FRAME_MAGIC
from spibot.sim.drone_camera import SimDroneCamera, render_model
from spibot.sim.world import SimWorld


class CameraServer:
    """Serve rendered frames to one drone program; `after_tick(t)` once per control tick."""

    def __init__(
        self, world: SimWorld, config: CameraPerceptionConfig, wait_for_renderer: bool = True
    ) -> None:
        """`wait_for_renderer`: lock-step (every due frame is rendered, the world waits for
        the previous one); False (paced): a frame due while one renders replaces the queued."""
        self.world, self.config = world, config
        self.wait_for_renderer = wait_for_renderer
        self.socket_name = f"spibot-sitl-camera-{secrets.token_hex(6)}"
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind("\0" + self.socket_name)
        self.listener.listen(2)
        self.listener.setblocking(False)
        self.client: socket.socket | None = None
        self._buffer = b""
        self._hello: dict | None = None
        self.streaming = False
        self._next_due: float | None = None
        self.frames = 0
        self.skipped = 0
        self.bytes_sent = 0
        self.bytes_received = 0  # the camera's hello and on/off lines
        self.render_s = 0.0
        self.toggles = 0
        self.truth: list[list[float]] = []  # [t, x, y, yaw] of each frame handed over
        self._jobs = threading.Condition()
        self._job: tuple | None = None
        self._closing = False
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._render_loop, name="camera", daemon=True)
        self._thread.start()
        self._ready.wait(60.0)  # the render model is compiled before the clock starts

    def sockets(self) -> list[socket.socket]:
        return [self.listener] + ([self.client] if self.client is not None else [])

    def on_readable(self, sock: socket.socket) -> None:
        if sock is self.listener:
            conn, _ = self.listener.accept()
            if self.client is not None:
                conn.close()  # one camera at a time
                return
            self.client, self._buffer, self._hello = conn, b"", None
            return
        try:
            data = sock.recv(4096)
        except OSError:
            data = b""
        if not data:
            self._drop()
            return
        self.bytes_received += len(data)
        self._buffer += data
        while b"\n" in self._buffer:
            line, self._buffer = self._buffer.split(b"\n", 1)
            self._command(line.decode().strip())

    def _command(self, line: str) -> None:
        if self._hello is None:
            self._hello = json.loads(line)
            return
        want = line == "on"
        if want != self.streaming:
            self.toggles += 1
        self.streaming = want
        if not want:
            self._next_due = None

    @property
    def period_s(self) -> float:
        rate = float((self._hello or {}).get("rate_hz", 15.0))
        return 1.0 / max(rate, 1e-3)

    def after_tick(self, t: float) -> None:
        """Hand the state of tick t to the renderer if the camera streams and a frame is due."""
        if self.client is None or not self.streaming or self._hello is None:
            return
        if self._next_due is not None and t < self._next_due - 1e-9:
            return
        period = self.period_s
        self._next_due = t if self._next_due is None else self._next_due
        while self._next_due <= t + 1e-9:
            self._next_due += period
        d = self.world.data
        job = (t, d.qpos.copy(), d.mocap_pos.copy(), d.mocap_quat.copy())
        symmetric = self.config.detector.target_yaw_symmetric
        relative = truth_relative(self.world.perception_truth(), symmetric)
        self.truth.append([t, *(round(v, 6) for v in relative)])
        with self._jobs:
            if self.wait_for_renderer:
                while self._job is not None and self._thread.is_alive():
                    self._jobs.wait(0.1)
            elif self._job is not None:
                self.skipped += 1  # paced: the renderer is behind, the older frame goes
            self._job = job
            self._jobs.notify_all()

    # -- the render thread -------------------------------------------------------------------
    def _render_loop(self) -> None:
        """Own GL context, own MjData: pose it from each job's state, render, send."""
        world, c = self.world, self.config
        data = mujoco.MjData(world.model)
        camera = SimDroneCamera(
            world.model,
            data,
            c.width,
            c.height,
            math.radians(c.attitude_noise_deg),
            np.random.default_rng([world.spec.seeds.perception, 0x5171]),
            view_model=render_model(world, c.render_cell_m),
            shadows=c.shadows,
        )
        self._ready.set()
        try:
            while not self._closing:
                with self._jobs:
                    while self._job is None and not self._closing:
                        self._jobs.wait(0.1)
                    job = self._job
                if job is None:
                    continue
                self._render_and_send(camera, data, job)
                with self._jobs:
                    self._job = None
                    self._jobs.notify_all()
        finally:
            camera.close()

    def _render_and_send(self, camera: SimDroneCamera, data: mujoco.MjData, job: tuple) -> None:
        t, qpos, mocap_pos, mocap_quat = job
        data.qpos[:], data.mocap_pos[:], data.mocap_quat[:] = qpos, mocap_pos, mocap_quat
        data.time = t
        start = time.perf_counter()
        frame = np.ascontiguousarray(camera.grab(t).image, dtype=np.uint8)
        self.render_s += time.perf_counter() - start
        height, width = frame.shape
        header = FRAME_HEADER.pack(FRAME_MAGIC, self.frames, t, width, height)
        client = self.client
        if client is None:
            return
        try:
            client.sendall(header + frame.tobytes())
        except OSError:
            return  # the main thread sees the closed socket and drops it
        self.frames += 1
        self.bytes_sent += len(header) + frame.size

    def _drop(self) -> None:
        if self.client is not None:
            self.client.close()
        self.client, self.streaming, self._next_due = None, False, None

    def counters(self) -> dict:
        return {
            "frames": self.frames,
            "bytes_in": self.bytes_received,
            "bytes_out": self.bytes_sent,
            "toggles": self.toggles,
            "skipped": self.skipped,
            "render_s": round(self.render_s, 3),
        }

    def close(self) -> None:
        with self._jobs:
            self._closing = True
            self._jobs.notify_all()
        self._thread.join(5.0)
        self._drop()
        self.listener.close()
