"""Render the printed parts of a finger with MuJoCo's offscreen renderer (docs/parts.png in the README).

    MUJOCO_GL=egl python docs/render_parts.py [FINGER_FILE] [--out docs/parts.png]

Without a finger file it renders the README's design (synth design problems/design_multi_object.toml).

Exports the STL parts (synth export --format stl) to a temporary directory, builds the MuJoCo model that carries them
(--meshes), poses it wrapped round the file's first cylinder (else at its first contact) and renders the printed
parts seen from above and aside, the model's own boxes and the pins hidden.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def render(finger: Path, out: Path, width: int = 720, height: int = 480, azimuth: float = 90.0,
           elevation: float = -60.0) -> Path:
    import mujoco
    from PIL import Image

    import synth
    from synth.exports.mjcf import joint_qpos, mjcf_string
    from synth.exports.parts import read_meshes
    from synth.model.finger import cylinder_situation

    f = synth.load(finger)
    with tempfile.TemporaryDirectory() as tmp:
        synth.export(f, tmp, fmt="stl")
        ms = read_meshes(tmp, f.design)
        spec = mujoco.MjSpec.from_string(mjcf_string(f.design, f.contacts, f.objects, f.palm, meshes=ms))
        half_z = max(float(np.max(np.abs(p["z_m"]))) for p in json.loads((Path(tmp) / "parts.json").read_text())[
            "parts"])
        for g in spec.geoms:  # the boxes and capsules of the model stay hidden: the solids are shown
            if not g.name.startswith("mesh_"):
                g.rgba = [0, 0, 0, 0]
            if g.name.startswith("mesh_") and g.name[5:].startswith(("crank", "coupler", "rocker", "output")):
                g.rgba = [0.2, 0.35, 0.6, 1]
            if g.name == "object_0":  # the first cylinder, as a cylinder as long as the finger is wide
                g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
                g.size = [g.size[0], 1.3 * half_z, 0]
                g.rgba = [0.95, 0.6, 0.3, 0.3]
        spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT,
                         rgb1=[1, 1, 1], rgb2=[1, 1, 1], width=8, height=8)
        m = spec.compile()
    d = mujoco.MjData(m)
    if f.objects:  # wrapped round its first cylinder
        o = f.objects[0]
        theta = cylinder_situation(f.design.finger, o.x, o.y, o.diameter / 2)[1]
    else:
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
    shown = [i for i in range(m.ngeom) if m.geom_rgba[i][3] > 0]  # frame what is shown: each geom's bounding sphere
    lo = np.min([d.geom_xpos[i] - m.geom_rbound[i] for i in shown], axis=0)
    hi = np.max([d.geom_xpos[i] + m.geom_rbound[i] for i in shown], axis=0)
    cam.lookat[:] = (lo + hi) / 2 + [0.0, 0.12 * (hi[1] - lo[1]), 0.0]  # a little up: the view is tilted
    cam.distance, cam.azimuth, cam.elevation = 1.1 * float(np.max(hi - lo)), azimuth, elevation
    opt = mujoco.MjvOption()
    r.update_scene(d, cam, opt)
    Image.fromarray(r.render()).save(out, optimize=True)
    r.close()
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("finger", nargs="?", help="finger file (default: the README's design, from synth design "
                    "problems/design_multi_object.toml --out DIR: DIR/design.toml)")
    ap.add_argument("--out", default=str(ROOT / "docs/parts.png"))
    a = ap.parse_args()
    if a.finger:
        print(render(Path(a.finger), Path(a.out)))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "synth", "design", str(ROOT / "problems/design_multi_object.toml"),
                            "--out", tmp], check=True, stdout=subprocess.DEVNULL)
            print(render(Path(tmp) / "design.toml", Path(a.out)))
