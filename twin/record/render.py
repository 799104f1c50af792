"""Off-screen renders of the MuJoCo scene, JPEG-encoded, for the recorders.

Frames are rendered from the joint-position snapshots the loop hands to the sinks (125 Hz), one
every ``every`` snapshots (default 4: 31.25 frames per simulated second), from the model's
``overview`` camera (or MuJoCo's free camera if the model has none), without shadows (a third of
the cost with Mesa's software rasterizer).

Rendering runs in a worker process, so that on a machine with two cores it overlaps with the
simulation instead of adding to it; the frames come back as JPEG bytes and go to the consumers
(the Rerun and MCAP sinks) with their simulated times. The worker is forked (Linux): it starts in
milliseconds instead of re-importing everything, and it touches nothing but MuJoCo and Pillow,
so the recorders' threads in the parent do not matter to it; it never runs exit handlers. Where
no OpenGL backend works, the worker says so, the run goes on without frames and the message is
printed once.
"""

from __future__ import annotations

import gc
import io
import multiprocessing
import os
import queue
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from twin.plant.feed_drive import CONTROL_PERIOD_S
from twin.record.children import die_with_parent, lost
from twin.sim.loop import SNAPSHOT_EVERY_STEPS
from twin.sim.rows import Sink

SNAPSHOT_HZ = 1.0 / (SNAPSHOT_EVERY_STEPS * CONTROL_PERIOD_S)
"""Rate of the loop's joint-position snapshots [1/s]."""
DEFAULT_FRAME_HZ = 30.0
"""Requested frames per simulated second (rounded to SNAPSHOT_HZ / n)."""
_DONE = "done"
_ERROR = "error"


def _warn(message: str) -> None:
    print(f"twin: {message}", file=sys.stderr)


def _render_worker(model_path: str, width: int, height: int, camera: str, quality: int,
                   tasks: multiprocessing.Queue, results: multiprocessing.Queue) -> None:
    """Worker process: render (times, qpos) tasks until None, answer (times, jpegs) per task."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the parent decides when to stop; finish the queue
    die_with_parent(signal.SIGKILL)                 # but a parent killed outright leaves no orphan behind
    tasks._writer.close()   # only the parent sends tasks: its death then ends a read in EOF, not a wait
    os.environ.setdefault("LP_NUM_THREADS", "1")     # one core for the rasterizer, the other simulates
    try:
        import mujoco
        from PIL import Image  # (the GL backend was chosen when twin was imported: twin.record.gl)

        model = mujoco.MjModel.from_xml_path(model_path)
        data = mujoco.MjData(model)
        cam = camera if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) >= 0 else -1
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:   # no GL backend here: report once, render nothing
        results.put((_ERROR, " ".join(str(exc).split()) or type(exc).__name__))
        while tasks.get() is not None:
            pass
        results.put((_DONE, None))
        return
    with renderer:
        while (task := tasks.get()) is not None:
            times, qpos = task
            jpegs = []
            for q in qpos:
                data.qpos[:] = q
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, camera=cam)
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
                buffer = io.BytesIO()
                Image.fromarray(renderer.render()).save(buffer, format="JPEG", quality=quality)
                jpegs.append(buffer.getvalue())
            results.put((times, jpegs))
    results.put((_DONE, None))


class FrameSink(Sink):
    """Renders every ``every``-th snapshot (in a worker process) and hands the JPEG frames to
    the consumers' ``write_frames``.

    Args:
        model_path: the MJCF of the run (the worker compiles its own copy).
        consumers: sinks that receive the frames.
        frame_hz: requested frames per simulated second.
        width, height: image size [px].
        camera: camera name; the free camera if the model has no such camera.
        quality: JPEG quality (1-95).
        warn: where the one-time "no renders" message goes.
    """

    def __init__(self, model_path: str | Path, consumers: Sequence[Sink], frame_hz: float = DEFAULT_FRAME_HZ,
                 width: int = 320, height: int = 240, camera: str = "overview", quality: int = 85,
                 warn: Callable[[str], None] = _warn):
        self.model_path, self.consumers = str(model_path), list(consumers)
        self.every = max(1, round(SNAPSHOT_HZ / frame_hz))
        self.frame_hz = SNAPSHOT_HZ / self.every
        self.width, self.height, self.camera, self.quality = width, height, camera, quality
        self._warn = warn
        self.frames = 0
        self.error: str | None = None
        self._worker = None

    def open(self, columns, info) -> None:
        super().open(columns, info)
        self._count = 0
        context = multiprocessing.get_context("fork")
        self._tasks, self._results = context.Queue(), context.Queue()
        self._worker = context.Process(target=_render_worker, daemon=True,
                                       args=(self.model_path, self.width, self.height, self.camera, self.quality,
                                             self._tasks, self._results))
        gc.freeze()   # the child's garbage collector then leaves the inherited objects' pages shared
        self._worker.start()
        gc.unfreeze()
        self._results._writer.close()   # only the worker answers: its death ends a half-read answer in EOF

    def write(self, block: np.ndarray) -> None:
        """Rows are not rendered; frames come from the snapshots."""

    def write_snapshots(self, times_s: np.ndarray, qpos: np.ndarray) -> None:
        if self._worker is None or self.error is not None or self._worker_died():
            return
        chosen = [k for k in range(len(times_s)) if (self._count + k) % self.every == 0]
        self._count += len(times_s)
        if chosen:
            self._tasks.put(([float(times_s[k]) for k in chosen], qpos[chosen].copy()))
        self._collect(block=False)

    def _collect(self, block: bool) -> bool:
        """Forward the frames that are ready; with ``block``, wait for the worker to finish.
        Returns whether the worker has finished."""
        while True:
            try:
                times, payload = self._results.get(timeout=0.5) if block else self._results.get_nowait()
            except (EOFError, OSError):     # the worker died in the middle of an answer
                self._worker_died()
                return False
            except queue.Empty:
                if block and not self._worker_died():
                    continue
                return False
            if times == _DONE:
                return True
            if times == _ERROR:
                self.error = payload
                self._warn(f"no off-screen rendering ({payload}); the run goes on without camera frames")
                continue
            self.frames += len(times)
            for consumer in self.consumers:
                consumer.write_frames(times, payload)

    def _worker_died(self) -> bool:
        """Whether the render worker is gone (killed, out of memory); then say so once: the run and its
        recordings go on without frames. Checked every block, so noticed within a fraction of a second
        (twin.record.children)."""
        how = lost(self._worker)
        if how is None:
            return False
        if self.error is None:
            self.error = f"the render worker {how}"
            self._warn(f"no more camera frames: {self.error}; the run goes on without them")
        return True

    def close(self, status: str) -> None:
        """Wait for the frames still being rendered; the consumers are closed after this sink."""
        if self._worker is None:
            return
        self._tasks.put(None)
        finished = self._collect(block=True)
        self._worker.join(timeout=10.0)
        if not finished or self._worker.is_alive():
            self._worker.terminate()
        self._worker = None
