"""simulate: one damped oscillator per mode, integrated exactly (Eq. 5), driven by force tracks."""

from __future__ import annotations

import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.simulate import run
from vfxmodal.math.synthesis import ModalBasis
from vfxmodal.values import Roi, Trajectory


def per_mode(value, count: int, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, float))
    if arr.size == 1:
        return np.full(count, float(arr[0]))
    if arr.size != count:
        raise ParameterError(f"{name}: expected one value or {count} (one per mode), got {arr.size}")
    return arr


class Simulate(NodeType):
    op = "simulate"
    doc = (
        "Modal dynamics over the shot's frames with the exact discrete solution of Eq. 5 (stable at any "
        "frame rate), and one frame either side (at rest before the first; the motion after the last) for "
        "the motion vectors of the first and last frames. time_scale is simulated seconds per second of "
        "playback: 24/1000 plays a 1000 fps capture in slow motion at 24 fps."
    )
    inputs = {
        "modes": Input("modes", "the modal basis"),
        "forces": Input("forces", "force tracks", True, True),
        "motion": Input("state", "motion the forces act on top of (a plate_motion: the filmed motion)", True),
    }
    params = {
        "time_scale": Param("float", 1.0, "simulated time per playback time", min=0, above=True),
        "mass": Param("floats", 1.0, "modal mass: one value or one per mode", min=0, above=True),
        "damping": Param(
            "floats", None, "damping ratio override: one value or one per mode (default: the file's)", min=0, max=10
        ),
    }
    output = "state"
    reads_shot = True

    def check(self, chk):
        facts = chk.facts("modes")
        count = facts.count
        top = max(facts.frequencies or [0.0])
        shown = top * chk.params["time_scale"]  # Hz of playback
        if shown > chk.shot.fps / 2:
            chk.warn(
                "time_scale",
                f"the {top:g} Hz mode plays at {shown:g} Hz, above half the shot's {chk.shot.fps:g} fps: it strobes "
                f"(aliases) in the render; time_scale <= {chk.shot.fps / 2 / top:.3g} shows it",
            )
        size = facts.size
        if size:  # the frame the modes cover (a mode bank's plate): a force outside it cannot act
            w, h = size
            for up, force in chk.all_facts("forces"):
                bad = [(x, y) for x, y in force.points or () if not (0 <= x <= w - 1 and 0 <= y <= h - 1)]
                if bad:
                    chk.problem("forces", f"{up}: point ({bad[0][0]:g}, {bad[0][1]:g}) is outside the {w}x{h} frame")
        for name in ("mass", "damping"):
            value = chk.params[name]
            if count is not None and isinstance(value, list) and len(value) not in (1, count):
                chk.problem(name, f"expected one value or {count} (one per mode of the mode file), got {len(value)}")

    def compute(self, ctx):
        modeset = ctx.input("modes")
        k = len(modeset.modes)
        scale = ctx.value("time_scale")
        if not scale > 0:
            raise ParameterError(f"time_scale: expected a positive number, got {scale}")
        damp = ctx.value("damping")
        dampings = per_mode(damp, k, "damping") if damp is not None else np.array([m.damping for m in modeset.modes])
        basis = ModalBasis(modeset)
        roi = Roi.parse(str(modeset.roi)) if modeset.roi else None
        x0, y0 = (roi.x, roi.y) if roi else (0, 0)
        ds = modeset.downscale

        def shape_at(p):  # plate pixels → the mode file's grid
            return basis.at((p[0] - x0) / ds, (p[1] - y0) / ds) * ds

        # one frame past the shot's last, so that its last frame's motion to the next (a warp's
        # forward vectors) is the motion that follows; before its first the object is at rest
        frames = list(range(ctx.shot.frames[0], ctx.shot.frames[-1] + 2))
        sources = [src for item in ctx.input("forces") for src in (item if isinstance(item, list) else [item])]
        traj = run(
            basis.frequencies,
            dampings,
            shape_at,
            sources,
            frames,
            scale / ctx.shot.fps,
            per_mode(ctx.value("mass"), k, "mass"),
            scale,
        )
        rest = np.zeros((1, *traj.state.shape[1:]))
        out = Trajectory([frames[0] - 1, *traj.frames], np.concatenate([rest, traj.state]), traj.omega)
        motion = ctx.input("motion")
        return out if motion is None else superposed(out, motion)


def superposed(simulated: Trajectory, motion: Trajectory) -> Trajectory:
    """The simulated motion added to another (the system is linear): q = q_sim + q_motion at each of the
    simulated frames, as a state of the simulation's frequencies; a frame the other lacks adds nothing."""
    if motion.state.shape[1] != simulated.state.shape[1]:
        raise ParameterError(
            f"motion: it has {motion.state.shape[1]} modes and the modes {simulated.state.shape[1]}: "
            "give a plate_motion of the same modes"
        )

    def coordinates(traj: Trajectory) -> np.ndarray:
        return traj.state[:, :, 0] - 1j * traj.state[:, :, 1] / traj.omega[None]

    theirs = dict(zip(motion.frames, coordinates(motion), strict=True))
    zero = np.zeros(simulated.state.shape[1], complex)
    q = coordinates(simulated) + np.stack([theirs.get(f, zero) for f in simulated.frames])
    omega = simulated.omega
    state = np.stack([q.real, -omega[None] * q.imag], axis=2)
    return Trajectory(list(simulated.frames), state, omega)


NODE = Simulate
