<!--
  Thesis 4-DOF half car, pitch plane (Camino dos Santos 1998, ch. 4, eq. 4.13 / 4.10).

  Nominal values of suspension_sim/parameters.py ("thesis-half"), written out so the
  file opens on its own (python -m mujoco.viewer --mjcf=mjcf/half_car/scene.xml, then
  load the "equilibrium" keyframe).  suspension_sim.model.build_spec() sets
  every physical value from parameters.py again; tests/test_model.py proves
  this file compiles to exactly that nominal model (every field, bit for bit),
  so change a value in parameters.py and here together.  See README.md.

  Axes: x forward, y left, z up.  Joint zero is the static equilibrium.
  heave      : body centre-of-mass vertical displacement y_c (m)
  pitch      : rotation about +y (rad); positive lowers the front = thesis psi
  travel_d/t : front/rear wheel displacement relative to the body along body z (m)
  The wheel bodies sit at the body CoM height in the kinematic chain (so the
  wheels move vertically in the linear limit and add no pitch inertia); the
  wheel geoms are drawn lower, visual only.
-->
<mujoco model="half_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="half_car">
      <geom contype="0" conaffinity="0" density="0" group="2"/>
      <site group="4" size="0.01"/>
      <default class="travel">
        <joint type="slide" axis="0 0 1" limited="true" range="-0.08 0.08"
               solreflimit="0.02 1" solimplimit="0.9 0.95 0.001"/>
      </default>
      <!-- force = K_p (ctrl - z) + F_static, pushing only (unilateral) -->
      <default class="tyre">
        <general gaintype="fixed" gainprm="1" biastype="affine" biasprm="0 -1 0"
                 gear="0 0 1 0 0 0" forcelimited="true" forcerange="0 1e10"/>
      </default>
      <!-- force on the travel joint; gear -1: positive ctrl pushes body up, wheel down -->
      <default class="strut">
        <general gaintype="fixed" gainprm="1" biastype="none" gear="-1" forcelimited="false"/>
      </default>
      <default class="body_visual">
        <geom rgba="0.2 0.4 0.8 1"/>
      </default>
      <default class="wheel_visual">
        <geom type="cylinder" size="0.25 0.1" pos="0 0 -0.3" quat="0.7071068 0.7071068 0 0" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- tyre reference points: wheel centres at equilibrium (world frame) -->
    <site name="road_ref_d" class="half_car" pos="1.1 0 0.55"/>
    <site name="road_ref_t" class="half_car" pos="-1.6 0 0.55"/>
    <body name="body" pos="0 0 0.55" childclass="half_car">
      <joint name="heave" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="640" diaginertia="2300 2300 2300"/>
      <geom name="body" class="body_visual" type="box" pos="-0.25 0 0" size="1.75 0.4 0.1"/>
      <body name="wheel_d" pos="1.1 0 0">
        <joint name="travel_d" class="travel"/>
        <inertial pos="0 0 0" mass="28.58" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_d" class="wheel_visual"/>
        <site name="tyre_d"/>
      </body>
      <body name="wheel_t" pos="-1.6 0 0">
        <joint name="travel_t" class="travel"/>
        <inertial pos="0 0 0" mass="28.58" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_t" class="wheel_visual"/>
        <site name="tyre_t"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="tyre_d" class="tyre" site="tyre_d" refsite="road_ref_d" gainprm="155900" biasprm="4000.9031333333337 -155900 -0"/>
    <general name="tyre_t" class="tyre" site="tyre_t" refsite="road_ref_t" gainprm="155900" biasprm="2838.236466666667 -155900 -0"/>
    <general name="strut_d" class="strut" joint="travel_d"/>
    <general name="strut_t" class="strut" joint="travel_t"/>
  </actuator>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0 0" qvel="0 0 0 0" ctrl="0 0 3720.5333333333338 2557.8666666666672"/>
  </keyframe>
</mujoco>
