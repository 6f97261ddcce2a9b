"""Design a tendon finger in Python, analyse it, plot it and export it.

    python examples/design_and_analyze.py [OUT_DIR]
"""
import math
import sys
from pathlib import Path

import synth
from synth.plots.figures import finger_figure, save

out = Path(sys.argv[1] if len(sys.argv) > 1 else "example_out")  # written into the current directory

# 1. What the finger must do: l1 = 50 mm, l2 free in 20..50 mm, Ta = 0.5 N·m, f1 = f2 at one grasp.
req = synth.Requirements(
    "tendon",
    {"proximal_length": synth.Fixed(0.050), "distal_length": synth.Free(0.020, 0.050),
     "actuation_torque": synth.Fixed(0.5)},
    targets=(synth.Contact(k1=0.030, k2=0.020, theta2=math.radians(45)),),
    closing_ejection_free=True,
)

# 2. A design, verified by the analysis core before it is returned.
res = synth.design(req)
print("success:", res.success, "|", res.message)
print(f"r2/r1 = {res.design.transmission.r2 / res.design.transmission.r1:.4f}, l2 = {1e3 * res.design.l2:.2f} mm")
for r in res.requirements:
    print(f"  {r.name}: {'met' if r.met else 'NOT met'}")

# 3. Everything the paper can say about it.
a = synth.analyze(res)
c = a.contacts[0]
print(f"f1 = {c.f1:.4f} N, f2 = {c.f2:.4f} N at the target; mu* = {a.mu_star:.4f}; "
      f"closing-ejection free: {a.closing_ejection_free}")

# 4. A drawing of the finger at its target, and a MuJoCo model.
print("wrote", save(finger_figure(res.design, c), out / "finger.png"))
print("wrote", synth.export(res, out / "finger.xml"))
