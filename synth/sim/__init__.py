"""MuJoCo checks of a design (:mod:`synth.sim.mujoco`, the ``sim`` extra) and their typed results
(:mod:`synth.sim.results`, readable without MuJoCo)."""
