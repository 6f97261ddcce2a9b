"""What other tools read: a design as a MuJoCo model (MJCF) and as drawings of its links (SVG, DXF).

Each writer reads a `synth.Design` and nothing else; `synth.sim` reads what these write.
"""
