<mujoco model="synth_finger">
  <compiler angle="radian" autolimits="true" />
  <option timestep="1e-4" integrator="implicitfast" solver="Newton" tolerance="1e-12" ccd_tolerance="1e-12" ccd_iterations="200" iterations="200" ls_iterations="50" gravity="0 0 0" />
  <default>
    <geom solref="2e-4 1" solimp="0.9999 0.9999 1e-3" condim="1" margin="0" density="2700" />
    <joint armature="0.00025000000000000001" damping="0.25" />
  </default>
  <worldbody>
    <site name="O" pos="0 0 0" size="0.00050000000000000001" />
    <body name="proximal_body" pos="0 0 0">
      <joint name="theta1" type="hinge" axis="0 0 1" pos="0 0 0" />
      <geom name="proximal" type="box" pos="0.025000000000000001 -0.0012500000000000002 0" size="0.025000000000000001 0.0012500000000000002 0.005000000000000001" contype="1" conaffinity="1" rgba="0.55 0.55 0.6 1" />
      <site name="O1" pos="0.050000000000000003 0 0" size="0.00050000000000000001" />
      <body name="distal_body" pos="0.050000000000000003 0 0" euler="0 0 0.78539816339744828">
        <joint name="theta2" type="hinge" axis="0 0 1" pos="0 0 0" ref="0.78539816339744828" />
        <geom name="distal" type="box" pos="0.01 -0.0012500000000000002 0" size="0.01 0.0012500000000000002 0.005000000000000001" contype="1" conaffinity="3" rgba="0.55 0.55 0.6 1" />
        <site name="tip" pos="0.02 0 0" size="0.00050000000000000001" />
        <geom name="distal_pulley" type="cylinder" size="0.0023431457505076196 0.005000000000000001" contype="0" conaffinity="0" group="2" rgba="0.2 0.4 0.8 0.4" mass="0" />
      </body>
      <geom name="proximal_pulley" type="cylinder" size="0.01 0.005000000000000001" contype="0" conaffinity="0" group="2" rgba="0.2 0.4 0.8 0.4" mass="0" />
    </body>
  </worldbody>
  <actuator>
    <motor name="drive" tendon="transmission" gear="100" ctrlrange="0 1" />
  </actuator>
  <tendon>
    <fixed name="transmission">
      <joint joint="theta1" coef="0.01" />
      <joint joint="theta2" coef="0.0023431457505076196" />
    </fixed>
  </tendon>
  <keyframe>
    <key name="contact_0" qpos="0 0.78539816339744828" ctrl="0.5" />
  </keyframe>
</mujoco>
