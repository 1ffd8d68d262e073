<!--
  Thesis 7-DOF full car with anti-roll bars (Camino dos Santos 1998, ch. 4 §4.5,
  appendix A, eqs. A.45-A.51 / A.31-A.37).

  Nominal values of suspension_sim/parameters.py ("thesis-full"), written out so the
  file opens on its own (python -m mujoco.viewer --mjcf=mjcf/full_car/scene.xml, then
  load the "equilibrium" keyframe).  suspension_sim.model.build_spec() sets
  every physical value from parameters.py again; tests/test_model.py proves
  this file compiles to exactly that nominal model (every field, bit for bit),
  so change a value in parameters.py and here together.  See README.md.

  Axes: x forward, y left, z up.  Joint zero is the static equilibrium.
  heave       : body centre-of-mass vertical displacement y_c (m)
  roll        : rotation about +x (rad); positive raises the left side = thesis theta
  pitch       : rotation about +y (rad); positive lowers the front = thesis psi
  travel_<c>  : wheel <c> displacement relative to the body along body z (m);
                corners de (front-left), dd (front-right), te (rear-left), td (rear-right)
  antiroll_front/rear : fixed tendons travel_left - travel_right, stiffness K_b/(2 b_c)^2
  The wheel bodies sit at the body CoM height in the kinematic chain (so the
  wheels move vertically in the linear limit and add no roll/pitch inertia);
  the wheel geoms are drawn lower, visual only.
-->
<mujoco model="full_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="full_car">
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
        <geom type="cylinder" size="0.3 0.1" pos="0 0 -0.25" quat="0.7071068 0.7071068 0 0" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- tyre reference points: wheel centres at equilibrium (world frame) -->
    <site name="road_ref_de" class="full_car" pos="1.1 0.75 0.55"/>
    <site name="road_ref_dd" class="full_car" pos="1.1 -0.75 0.55"/>
    <site name="road_ref_te" class="full_car" pos="-1.8 0.75 0.55"/>
    <site name="road_ref_td" class="full_car" pos="-1.8 -0.75 0.55"/>
    <body name="body" pos="0 0 0.55" childclass="full_car">
      <joint name="heave" type="slide" axis="0 0 1"/>
      <joint name="roll" type="hinge" axis="1 0 0"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="1460" diaginertia="460 2460 2920"/>
      <geom name="body" class="body_visual" type="box" pos="-0.35 0 0" size="1.85 0.6 0.15"/>
      <body name="wheel_de" pos="1.1 0.75 0">
        <joint name="travel_de" class="travel"/>
        <inertial pos="0 0 0" mass="40" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_de" class="wheel_visual"/>
        <site name="tyre_de"/>
      </body>
      <body name="wheel_dd" pos="1.1 -0.75 0">
        <joint name="travel_dd" class="travel"/>
        <inertial pos="0 0 0" mass="40" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_dd" class="wheel_visual"/>
        <site name="tyre_dd"/>
      </body>
      <body name="wheel_te" pos="-1.8 0.75 0">
        <joint name="travel_te" class="travel"/>
        <inertial pos="0 0 0" mass="35.5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_te" class="wheel_visual"/>
        <site name="tyre_te"/>
      </body>
      <body name="wheel_td" pos="-1.8 -0.75 0">
        <joint name="travel_td" class="travel"/>
        <inertial pos="0 0 0" mass="35.5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_td" class="wheel_visual"/>
        <site name="tyre_td"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <fixed name="antiroll_front" stiffness="0" springlength="0">
      <joint joint="travel_de" coef="1"/>
      <joint joint="travel_dd" coef="-1"/>
    </fixed>
    <fixed name="antiroll_rear" stiffness="0" springlength="0">
      <joint joint="travel_te" coef="1"/>
      <joint joint="travel_td" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="tyre_de" class="tyre" site="tyre_de" refsite="road_ref_de" gainprm="175500" biasprm="4837.344827586206 -175500 -0"/>
    <general name="tyre_dd" class="tyre" site="tyre_dd" refsite="road_ref_dd" gainprm="175500" biasprm="4837.344827586206 -175500 -0"/>
    <general name="tyre_te" class="tyre" site="tyre_te" refsite="road_ref_te" gainprm="175500" biasprm="3064.6101724137934 -175500 -0"/>
    <general name="tyre_td" class="tyre" site="tyre_td" refsite="road_ref_td" gainprm="175500" biasprm="3064.6101724137934 -175500 -0"/>
    <general name="strut_de" class="strut" joint="travel_de"/>
    <general name="strut_dd" class="strut" joint="travel_dd"/>
    <general name="strut_te" class="strut" joint="travel_te"/>
    <general name="strut_td" class="strut" joint="travel_td"/>
  </actuator>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0 0 0 0 0" qvel="0 0 0 0 0 0 0" ctrl="0 0 0 0 4444.944827586206 4444.944827586206 2716.3551724137933 2716.3551724137933"/>
  </keyframe>
</mujoco>
