<!--
  1-DOF leg on a boom: the hip slides vertically (the boom), the leg is a prismatic joint driven
  by a force actuator, the foot touches a ground plate.

  The values here are the defaults of course_lib.leg.LegParameters; course_lib.leg.boom_leg()
  writes its parameters over them, so this file also loads on its own in MuJoCo's viewer.

  Joint coordinates are the lesson's quantities:
    boom (slide, +z)  qpos = hip height above the ground's surface, m
    leg  (slide, -z)  qpos = leg_length, the leg's extension from its rest length, m:
                       positive extends (foot away from hip), negative compresses
  The actuator force acts along the leg: positive pushes the foot down and the hip up.
  The ground is a plate on a vertical spring behind a stiff contact (force = stiffness x deflection).
-->
<mujoco model="boom_leg">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81"/>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.95 0.95 1" rgb2="0.65 0.72 0.8" width="64" height="64"/>
  </asset>
  <worldbody>
    <light pos="0 -2 2" dir="0 1 -1"/>
    <body name="ground" gravcomp="1">
      <joint name="ground_spring" type="slide" axis="0 0 1" stiffness="10000" damping="60"/>
      <geom name="ground" type="box" size="0.4 0.4 0.02" pos="0 0 -0.02" mass="1" contype="1" conaffinity="1"
            solref="0.002 1" solimp="0.95 0.99 0.001" condim="1" rgba="0.5 0.6 0.5 1"/>
    </body>
    <body name="hip">
      <joint name="boom" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.002 0.002 0.002"/>
      <geom name="hip" type="box" size="0.06 0.06 0.04" rgba="0.2 0.45 0.8 1"/>
      <body name="foot" pos="0 0 -0.35">
        <joint name="leg" type="slide" axis="0 0 -1" range="-0.2 0.2" damping="0"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="shin" type="capsule" fromto="0 0 0 0 0 0.3" size="0.012" rgba="0.9 0.5 0.1 1"/>
        <geom name="foot" type="sphere" size="0.025" contype="1" conaffinity="1"
              solref="0.002 1" solimp="0.95 0.99 0.001" condim="1" rgba="0.1 0.1 0.1 1"/>
        <site name="foot" size="0.01"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="leg_force" joint="leg"/>
  </actuator>
</mujoco>
