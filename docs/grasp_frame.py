"""Regenerate docs/grasp_frame.png: the README's main design (problems/design_multi_object.toml) at the end of its
closing run on the first cylinder in MuJoCo. Run: MUJOCO_GL=egl python docs/grasp_frame.py"""
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        run = [sys.executable, "-m", "synth"]
        subprocess.run(run + ["design", str(ROOT / "problems/design_multi_object.toml"), "--out", str(out)], check=True,
                       stdout=subprocess.DEVNULL)
        subprocess.run(run + ["simulate", str(out / "design.toml"), "--video", str(out / "grasp.gif")], check=True,
                       stdout=subprocess.DEVNULL)
        im = Image.open(out / "grasp.gif")
        im.seek(im.n_frames - 1)
        frame = im.convert("RGB")
        w, h = frame.size
        frame.crop((0, h // 10, w, h)).save(ROOT / "docs/grasp_frame.png", optimize=True)


if __name__ == "__main__":
    main()
