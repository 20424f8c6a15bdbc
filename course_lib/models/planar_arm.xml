<!--
  2-link planar arm in the vertical x-z plane, torque-driven, with a wall and a table to push on.

  The values here are the defaults of course_lib.arm.ArmParameters; course_lib.arm.planar_arm()
  writes its parameters over them (and removes the environment bodies not asked for), so this
  file also loads on its own in MuJoCo's viewer.

  Conventions: task space is [x, z]; q = 0 is the arm stretched along +x; joint axes are -y, so a
  positive angle turns the arm from +x towards +z.

  Environment surfaces are plates on spring joints behind a stiff contact: at rest the contact
  force equals stiffness x deflection of the plate, a clean spring law the course can predict.
  Only the tip sphere collides (contype/conaffinity 1); the links pass through everything.
-->
<mujoco model="planar_arm">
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
    <geom name="base" type="cylinder" size="0.04 0.03" zaxis="0 1 0" rgba="0.3 0.3 0.3 1"/>
    <body name="link1">
      <joint name="q1" type="hinge" axis="0 -1 0" damping="0"/>
      <inertial pos="0.25 0 0" mass="1" diaginertia="1e-5 0.0208333 0.0208333"/>
      <geom name="link1" type="capsule" fromto="0 0 0 0.5 0 0" size="0.02" rgba="0.2 0.45 0.8 1"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="q2" type="hinge" axis="0 -1 0" damping="0"/>
        <inertial pos="0.25 0 0" mass="1" diaginertia="1e-5 0.0208333 0.0208333"/>
        <geom name="link2" type="capsule" fromto="0 0 0 0.5 0 0" size="0.02" rgba="0.9 0.5 0.1 1"/>
        <site name="tip" pos="0.5 0 0" size="0.01"/>
        <geom name="tip" type="sphere" pos="0.5 0 0" size="0.02" contype="1" conaffinity="1"
              solref="0.002 1" solimp="0.95 0.99 0.001" condim="3" friction="0.2" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
    <!-- Wall: its face is at x = wall_x (the body's position); the plate slides along x on a spring. -->
    <body name="wall" pos="0.7 0 0" gravcomp="1">
      <joint name="wall_spring" type="slide" axis="1 0 0" stiffness="5000" damping="40"/>
      <geom name="wall" type="box" size="0.01 0.2 0.8" pos="0.01 0 0" mass="0.5" contype="1" conaffinity="1"
            solref="0.002 1" solimp="0.95 0.99 0.001" condim="3" friction="0.2" rgba="0.6 0.6 0.6 0.6"/>
    </body>
    <!-- Table: its top is at z = table_z (the body's position); the plate slides along z on a spring. -->
    <body name="table" pos="0 0 -0.3" gravcomp="1">
      <joint name="table_spring" type="slide" axis="0 0 1" stiffness="5000" damping="40"/>
      <geom name="table" type="box" size="1.2 0.2 0.01" pos="0 0 -0.01" mass="0.5" contype="1" conaffinity="1"
            solref="0.002 1" solimp="0.95 0.99 0.001" condim="3" friction="0.2" rgba="0.6 0.5 0.4 0.6"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau1" joint="q1"/>
    <motor name="tau2" joint="q2"/>
  </actuator>
</mujoco>
