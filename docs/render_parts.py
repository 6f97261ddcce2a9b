"""Render the printed parts of a finger with MuJoCo's offscreen renderer (docs/parts.png in the README).

    MUJOCO_GL=egl python docs/render_parts.py [FINGER_FILE] [--out docs/parts.png]

Exports the STL parts (synth export --format stl) to a temporary directory, builds the MuJoCo model that carries them
(--meshes), poses it at the file's first contact and renders it seen from above and aside, the pins hidden.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def render(finger: Path, out: Path, width: int = 720, height: int = 420, azimuth: float = 120.0,
           elevation: float = -35.0) -> Path:
    import mujoco
    from PIL import Image

    import synth
    from synth.exports.mjcf import joint_qpos, mjcf_string
    from synth.exports.parts import read_meshes

    f = synth.load(finger)
    with tempfile.TemporaryDirectory() as tmp:
        synth.export(f, tmp, fmt="stl")
        ms = read_meshes(tmp, f.design)
        spec = mujoco.MjSpec.from_string(mjcf_string(f.design, f.contacts, f.objects, f.palm, meshes=ms))
        for g in spec.geoms:  # the boxes and capsules of the model stay hidden: the solids are shown
            if not g.name.startswith("mesh_") and not g.name.startswith("object_"):
                g.rgba = [0, 0, 0, 0]
            if g.name.startswith("object_"):
                g.rgba = [0.95, 0.6, 0.3, 0.35]
        spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT,
                         rgb1=[1, 1, 1], rgb2=[1, 1, 1], width=8, height=8)
        m = spec.compile()
    d = mujoco.MjData(m)
    theta = f.contacts[0].theta if f.contacts else np.zeros(f.design.n)
    for name, q in joint_qpos(f.design, theta).items():
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j >= 0:
            d.qpos[m.jnt_qposadr[j]] = q
    mujoco.mj_forward(m, d)
    m.vis.headlight.ambient[:] = [0.45, 0.45, 0.45]
    m.vis.headlight.diffuse[:] = [0.6, 0.6, 0.6]
    m.vis.global_.offwidth, m.vis.global_.offheight = width, height
    r = mujoco.Renderer(m, height, width)
    cam = mujoco.MjvCamera()
    reach = sum(f.design.finger.lengths)
    cam.lookat[:] = [0.35 * reach, 0.15 * reach, 0.0]
    cam.distance, cam.azimuth, cam.elevation = 1.25 * reach, azimuth, elevation
    opt = mujoco.MjvOption()
    r.update_scene(d, cam, opt)
    Image.fromarray(r.render()).save(out, optimize=True)
    r.close()
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("finger", nargs="?", default=str(ROOT / "problems/three_phalanx_linkage.toml"))
    ap.add_argument("--out", default=str(ROOT / "docs/parts.png"))
    a = ap.parse_args()
    print(render(Path(a.finger), Path(a.out)))
