<!--
  Quanser active-suspension bench (Bocca et al., eqs. 38-40, Table 1).

  Nominal values of suspension_sim/parameters.py ("quanser-bench"), written out so the
  file opens on its own (python -m mujoco.viewer --mjcf=mjcf/quanser_bench/scene.xml, then
  load the "equilibrium" keyframe).  suspension_sim.model.build_spec() sets
  every physical value from parameters.py again; tests/test_model.py proves
  this file compiles to exactly that nominal model (every field, bit for bit),
  so change a value in parameters.py and here together.  See README.md.

  Joint zero is the static equilibrium (keyframe "equilibrium").
  heave  : sprung-mass (1/4 body) displacement z_s from equilibrium (m)
  travel : unsprung-mass displacement relative to the sprung mass, z_us - z_s (m)
  act[0] : road-plate height z_r (m), integrated from the road velocity ctrl
-->
<mujoco model="quanser_bench">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <default class="quanser_bench">
      <geom contype="0" conaffinity="0" density="0" group="2"/>
      <site group="4" size="0.005"/>
      <!-- physical spring k_s and damper B_s between the masses -->
      <default class="travel">
        <joint type="slide" axis="0 0 1" limited="true" range="-0.04 0.04"
               stiffness="0" springref="0" damping="0"
               solreflimit="0.02 1" solimplimit="0.9 0.95 0.001"/>
      </default>
      <!-- tyre: ctrl = road velocity, act = road height z_r (integrator);
           force = k_us (z_r - z) - B_us z' + F_static, pushing only -->
      <default class="tyre">
        <general dyntype="integrator" gaintype="fixed" gainprm="1" biastype="affine" biasprm="0 -1 0"
                 gear="0 0 1 0 0 0" forcelimited="true" forcerange="0 1e10"/>
      </default>
      <!-- tyre damping on the road velocity: force = B_us ctrl (same ctrl as the tyre) -->
      <default class="road_damper">
        <general gaintype="fixed" gainprm="1" biastype="none" gear="0 0 1 0 0 0" forcelimited="false"/>
      </default>
      <!-- motor F_c on the travel joint; gear -1: positive ctrl pushes the sprung mass up -->
      <default class="strut">
        <general gaintype="fixed" gainprm="1" biastype="none" gear="-1" forcelimited="false"/>
      </default>
      <default class="sprung_visual">
        <geom rgba="0.2 0.4 0.8 1"/>
      </default>
      <default class="unsprung_visual">
        <geom rgba="0.8 0.5 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="rail" class="quanser_bench" type="box" size="0.01 0.01 0.3" pos="-0.12 0 0.3" rgba="0.6 0.6 0.6 1"/>
    <!-- tyre reference point: the unsprung-mass centre at equilibrium (world frame) -->
    <site name="road_ref" class="quanser_bench" pos="0 0 0.2"/>
    <body name="sprung" pos="0 0 0.4" childclass="quanser_bench">
      <joint name="heave" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1.455" diaginertia="1 1 1"/>
      <geom name="sprung" class="sprung_visual" type="box" size="0.1 0.08 0.02"/>
      <body name="unsprung" pos="0 0 -0.2">
        <joint name="travel" class="travel" stiffness="900" springref="-0.015859500000000002" damping="7.5"/>
        <inertial pos="0 0 0" mass="1" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="unsprung" class="unsprung_visual" type="box" size="0.08 0.06 0.02"/>
        <geom name="spring" class="sprung_visual" type="capsule" fromto="0 0 0 0 0 0.2" size="0.008"/>
        <geom name="tyre" class="unsprung_visual" type="capsule" fromto="0 0 0 0 0 -0.09" size="0.012"/>
        <site name="tyre"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="tyre" class="tyre" site="tyre" refsite="road_ref" gainprm="2500" biasprm="24.083550000000002 -2500 -5"/>
    <general name="road_damper" class="road_damper" site="tyre" refsite="road_ref" gainprm="5"/>
    <general name="strut" class="strut" joint="travel"/>
  </actuator>

  <keyframe>
    <key name="equilibrium" qpos="0 0" qvel="0 0" act="0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
