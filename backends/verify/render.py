"""``render_motion``: the simulated performance, rendered offscreen by MuJoCo.

MUJOCO_GL must be chosen before ``mujoco`` is imported: :func:`select_gl` sets ``egl``
(Mesa's llvmpipe works without a GPU) unless the user set one, and :func:`render_motion`
reports a missing GL backend as one LabanError line. Output by suffix: ``.png`` (one
frame, or a contact sheet of key frames), ``.gif`` (ffmpeg palette, through imageio-ffmpeg)
or ``.mp4`` (h264). The current score symbol(s) are written in a caption band under the
picture.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from laban.backends.simmodel import select_gl
from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["render_motion", "select_gl", "render_frames", "write_video"]

_SUFFIXES = (".png", ".gif", ".mp4")


APT_EGL = "apt-get install -y --no-install-recommends libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri libgbm1"


def _no_gl(e: BaseException) -> LabanError:
    gl = os.environ.get("MUJOCO_GL", "?")
    why = str(e).splitlines()[0] if str(e) else type(e).__name__
    # One line, no traceback: what failed, why, and what to install.
    err = LabanError(Diagnostic(
        "VER-E201", Severity.ERROR,
        f"no OpenGL backend for offscreen rendering (MUJOCO_GL={gl}: {why[:160]}); "
        f"install Mesa's EGL ({APT_EGL}) and use MUJOCO_GL=egl"))
    err.exit_code = 1
    return err


def _renderer(model, width: int, height: int):
    import mujoco

    import warnings

    context = getattr(mujoco, "GLContext", None)
    if getattr(context, "__module__", "") == "mujoco.glfw" and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        # mujoco was imported before MUJOCO_GL was set (select_gl): GLFW with no display
        # fails deep in MuJoCo, at times by aborting the process
        raise _no_gl(RuntimeError("mujoco was imported before MUJOCO_GL was set, so it uses GLFW, "
                                  "which needs a display; set MUJOCO_GL=egl before importing mujoco"))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # glfw warns before it fails
            return mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # no EGL/OSMesa/display: one line, no traceback
        raise _no_gl(e) from None


_SIDE_RGBA = {"left_arm": (0.25, 0.45, 0.95, 1), "right_arm": (0.9, 0.3, 0.25, 1), "head": (0.95, 0.8, 0.3, 1),
              "torso": (0.75, 0.75, 0.78, 1)}


def _colour(sm) -> None:
    """Left arm blue, right arm red, head gold, the rest light grey: sides at a glance."""
    m = sm.model
    group_of = {j: g for g, js in sm.robot.groups.items() for j in js}
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        side = None
        while b > 0 and side is None:
            for k in range(m.body_jntnum[b]):
                side = group_of.get(m.joint(m.body_jntadr[b] + k).name) or side
            b = int(m.body_parentid[b])
        m.geom_rgba[g] = _SIDE_RGBA.get(side or "torso", _SIDE_RGBA["torso"])


def _prepare_visual(model, width: int, height: int) -> None:
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.quality.shadowsize = 1024  # shadows dominate the frame cost (notes: 45 -> 9 ms)
    model.vis.quality.offsamples = 0


_FONT_CACHE: dict[int, Any] = {}


def _caption(img: np.ndarray, lines: list[str], band: int) -> np.ndarray:
    """The picture with a white band below it holding ``lines`` (Pillow if present, else
    a tiny built-in bitmap font is not worth it: the band stays plain)."""
    h, w, _ = img.shape
    out = np.full((h + band, w, 3), 255, np.uint8)
    out[:h] = img
    try:
        from PIL import Image, ImageDraw, ImageFont
    except ImportError:
        return out
    size = 14
    font = _FONT_CACHE.get(size)
    if font is None:
        font = None
        for cand in ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"):
            try:
                font = ImageFont.truetype(cand, size)
                break
            except OSError:
                continue
        if font is None:
            font = ImageFont.load_default()
        _FONT_CACHE[size] = font
    im = Image.fromarray(out)
    dr = ImageDraw.Draw(im)
    y = h + 4
    for ln in lines:
        dr.text((6, y), ln, fill=(20, 20, 20), font=font)
        y += size + 3
    return np.asarray(im)


def _current_symbols(traj, t: float) -> list[str]:
    """The symbols in motion at ``t``: per column, the next key frame symbol at or after t."""
    seen: dict[str, str] = {}
    last: dict[str, str] = {}
    for k in traj.keyframes:
        for s in k.symbols:
            if k.time < t - 1e-6:
                last[s["column"]] = s["value"]
            elif s["column"] not in seen:
                seen[s["column"]] = f"{s['value']}" + (f" (line {s['line']})" if s.get("line") else "")
    cols = ("head", "left_arm", "left_forearm", "right_arm", "right_forearm", "torso")
    out = []
    for c in cols:
        if c in seen:
            out.append(f"{c}: {seen[c]}")
    return out


def render_frames(sm, traj, sim, times: list[float], *, width: int = 480, height: int = 360, camera: dict | None = None,
                  band: int | None = None) -> list[np.ndarray]:
    """RGB frames of the simulated motion at ``times`` [s], caption band included."""
    import mujoco

    m = sm.model
    _prepare_visual(m, width, height)
    _colour(sm)
    band = band or 22 + 17 * 6
    r = _renderer(m, width, height)
    d = mujoco.MjData(m)
    cam = mujoco.MjvCamera()
    d.qpos[sm.qpos_adr] = sim.q[0]
    mujoco.mj_forward(m, d)
    # Look at the torso from the front-left, the whole upper body in view.
    torso = m.body(sm.robot.torso_frame).id if sm.robot.torso_frame in [m.body(i).name for i in range(m.nbody)] else 0
    center = d.xpos[torso].copy()
    xm = d.xmat[torso].reshape(3, 3)
    fwd = xm @ np.asarray(sm.robot.laban_axes[0])
    up = xm @ np.asarray(sm.robot.laban_axes[2])
    extent = float(np.max(np.linalg.norm(d.xpos[1:] - center, axis=1))) if m.nbody > 1 else 1.0
    cam.lookat[:] = center + up * 0.1 * extent
    cam.distance = 1.8 * max(extent, 0.2) if camera is None else camera.get("distance", 1.8 * extent)
    # azimuth: MuJoCo measures it in the world xy plane; face the robot, a little to its left
    az = np.degrees(np.arctan2(fwd[1], fwd[0]))
    cam.azimuth = az + 180 - 25 if camera is None else camera.get("azimuth", az + 155)
    cam.elevation = -12 if camera is None else camera.get("elevation", -12)
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 1
    frames = []
    try:
        for t in times:
            d.qpos[sm.qpos_adr] = sim.q_at(t)
            mujoco.mj_kinematics(m, d)
            r.update_scene(d, camera=cam, scene_option=opt)
            img = r.render()
            lines = [f"{traj.gesture} on {sm.robot.name}   t = {t:5.2f} s"] + _current_symbols(traj, t)
            frames.append(_caption(img, lines, band))
    finally:
        r.close()
    return frames


def render_motion(source: Any, robot: str = "pepper", output: "str | Path" = "motion.gif", *, fps: float = 20.0,
                  width: int = 480, height: int = 360, time: float | None = None, seed: int = 0) -> dict:
    """Compile ``source`` for ``robot``, simulate it and write ``output``.

    ``.png``: the frame at ``time`` [s], or (``time`` None) a contact sheet of the key
    frames; ``.gif``/``.mp4``: the whole motion at ``fps``. Returns ``{"path", "frames",
    "seconds"}``."""
    out = Path(output)
    if out.suffix.lower() not in _SUFFIXES:
        raise LabanError(Diagnostic("VER-E202", Severity.ERROR, f"cannot render to {out.name!r}",
                                    hint="the output must end in .png, .gif or .mp4"))
    select_gl()
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import mujoco  # noqa: F401
    except Exception as e:  # MUJOCO_GL=osmesa without libosmesa6 fails at import
        raise _no_gl(e) from None
    from laban.backends.compile import DEFAULT_RATE, compile_score, load_score
    from laban.backends.robots import get_robot
    from laban.backends.simmodel import sim_model_for
    from laban.backends.playback import simulate

    rob = get_robot(robot)
    score = load_score(source, seed=seed)
    traj = compile_score(score, rob, rate=DEFAULT_RATE)
    sm = sim_model_for(rob)
    sim = simulate(sm, traj)
    end = float(sim.times[-1])
    suffix = out.suffix.lower()
    if suffix == ".png":
        if time is not None:
            frames = render_frames(sm, traj, sim, [min(max(time, 0.0), end)], width=width, height=height)
            img = frames[0]
        else:
            kts = [k.time for k in traj.keyframes] or [0.0]
            frames = render_frames(sm, traj, sim, kts, width=width // 2 * 2, height=height)
            img = _sheet(frames)
        _write_png(out, img)
        return {"path": str(out), "frames": len(frames), "seconds": end}
    times = list(np.arange(0.0, end, 1.0 / fps))
    frames = render_frames(sm, traj, sim, times, width=width, height=height)
    _write_video(out, frames, fps)
    return {"path": str(out), "frames": len(frames), "seconds": end}


def _sheet(frames: list[np.ndarray], cols: int = 4) -> np.ndarray:
    h, w, _ = frames[0].shape
    rows = (len(frames) + cols - 1) // cols
    cols = min(cols, len(frames))
    sheet = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for i, f in enumerate(frames):
        r, c = divmod(i, cols)
        sheet[r * h:(r + 1) * h, c * w:(c + 1) * w] = f
    return sheet


def _write_png(path: Path, img: np.ndarray) -> None:
    try:
        import imageio.v3 as iio
    except ImportError:
        raise LabanError(Diagnostic("VER-E203", Severity.ERROR, "writing images needs imageio",
                                    hint="pip install 'laban[media]'")) from None
    iio.imwrite(path, img)


def _write_video(path: Path, frames: list[np.ndarray], fps: float) -> None:
    try:
        import imageio_ffmpeg
    except ImportError:
        raise LabanError(Diagnostic("VER-E203", Severity.ERROR, "writing .gif/.mp4 needs imageio-ffmpeg",
                                    hint="pip install 'laban[media]'")) from None
    h, w, _ = frames[0].shape
    h2, w2 = h - h % 2, w - w % 2
    if path.suffix.lower() == ".mp4":
        gen = imageio_ffmpeg.write_frames(str(path), (w2, h2), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                          macro_block_size=1, quality=7, ffmpeg_log_level="error")
    else:
        # ffmpeg's palettegen/paletteuse: imageio's own GIF quantizer shifts colours
        gen = imageio_ffmpeg.write_frames(
            str(path), (w2, h2), fps=fps, codec="gif", pix_fmt_out="pal8", macro_block_size=1, quality=None, ffmpeg_log_level="error",
            output_params=["-filter_complex", "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse", "-loop", "0"])
    gen.send(None)
    try:
        for f in frames:
            gen.send(np.ascontiguousarray(f[:h2, :w2]))
    finally:
        gen.close()


def write_video(frames: list[np.ndarray], path: "str | Path", fps: float) -> Path:
    """RGB frames to an .mp4 (h264) or .gif (ffmpeg's palette) at ``fps``."""
    path = Path(path)
    _write_video(path, frames, fps)
    return path
