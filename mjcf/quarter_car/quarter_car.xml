<!--
  Thesis 2-DOF quarter car (Camino dos Santos 1998, ch. 4, eq. 4.4 / 4.1).

  Nominal values of suspension_sim/parameters.py ("thesis-quarter"), written out so the
  file opens on its own (python -m mujoco.viewer --mjcf=mjcf/quarter_car/scene.xml, then
  load the "equilibrium" keyframe).  suspension_sim.model.build_spec() sets
  every physical value from parameters.py again; tests/test_model.py proves
  this file compiles to exactly that nominal model (every field, bit for bit),
  so change a value in parameters.py and here together.  See README.md.

  Joint zero is the static equilibrium (keyframe "equilibrium").
  heave  : body vertical displacement from equilibrium (m)
  travel : wheel displacement relative to the body, along the body z axis (m)
-->
<mujoco model="quarter_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="quarter_car">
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
        <geom rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- tyre reference point: the wheel centre at equilibrium (world frame); z is 0.55 - 0.3
         in floating point, so the tyre length is exactly 0 at the keyframe -->
    <site name="road_ref" class="quarter_car" pos="0 0 0.25000000000000006"/>
    <body name="body" pos="0 0 0.55" childclass="quarter_car">
      <joint name="heave" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="288.9" diaginertia="1 1 1"/>
      <geom name="body" class="body_visual" type="box" size="0.25 0.25 0.08"/>
      <body name="wheel" pos="0 0 -0.3">
        <joint name="travel" class="travel"/>
        <inertial pos="0 0 0" mass="28.58" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel" class="wheel_visual" type="cylinder" size="0.25 0.1" quat="0.7071068 0.7071068 0 0"/>
        <geom name="strut" class="body_visual" type="capsule" fromto="0 0 0 0 0 0.3" size="0.02"/>
        <site name="tyre"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="tyre" class="tyre" site="tyre" refsite="road_ref"
             gainprm="155900" biasprm="3114.4788 -155900 -0"/>
    <general name="strut" class="strut" joint="travel"/>
  </actuator>

  <keyframe>
    <key name="equilibrium" qpos="0 0" qvel="0 0" ctrl="0 2834.109"/>
  </keyframe>
</mujoco>
