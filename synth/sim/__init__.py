"""MuJoCo checks of a design (`synth.sim.mujoco`, the ``sim`` extra) and their typed results
(`synth.sim.results`, readable without MuJoCo)."""
