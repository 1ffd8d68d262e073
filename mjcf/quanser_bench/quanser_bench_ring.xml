<!--
  Quanser active-suspension bench on a ring tyre (the "ring" tier; see README.md).

  The same bench as quanser_bench.xml, but the tyre's spring k_us and damper
  B_us are the joint "tread" between the unsprung mass and a light tread body
  (m_t = 0.05 kg, 5% of M_us: the tyre's tread band, below the unsprung
  mass, which keeps the paper's M_us), centred on the unsprung mass; the
  tread's sphere "tyre" (radius 0.1 m, the contact tier's) touches the road
  plate, a mocap body, through a hard contact.  The plate only moves
  vertically, so there is nothing to envelope: what this tier adds over the
  point tyre is the tread's mass, riding on the plate, and a contact that
  lifts off.  The spring-damper acts on the tread's own motion, so the
  tyre's B_us (z_r' - z_us') needs no road damper: the tread follows the
  plate's velocity.  The road velocity stays the ctrl of "road" (an
  integrator whose activation is the plate height z_r; it applies no force);
  suspension_sim.model.step and suspension_sim.tyres move the plate to the
  middle of each physics step.  Nominal values of suspension_sim/parameters.py
  ("quanser-bench"); tests/test_model.py holds this file equal to the model
  build_spec(..., PhysicsOptions(tyre="ring")) makes.

  Contact parameters (the default class "tyre_ring", and <option>), as in
  the thesis models' ring files:
  solref  = "-K_c/m_t -0.2 sqrt(K_c m_t)/m_t", K_c = 200 k_us: one contact
            (a sphere on a box) as stiff as the two a car's ring rests on at a
            grid vertex (model.RING_ON_PLATE), so the ring's compliance is 0.5%
            of the tyre's, as on the cars (at 100 k_us the bench's states part
            from the point tier's by 6.5e-3, at 200 by 3.3e-3); damped at 0.1 of
            critical; its mode, sqrt(K_c/m_t) = 3162 rad/s, is well inside
            RK4's limit at 0.2 ms.
  solimp  = "0.0001 0.0001 ...": constant impedance: no virtual mass on the ring.
  diagexact: the exact inverse mass, so K_c is the contact's stiffness.
  condim  = 1, margin = 0: a vertical force only, exactly 0 when airborne.
-->
<mujoco model="quanser_bench_ring">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0002" integrator="RK4" gravity="0 0 -9.81">
    <flag diagexact="enable"/>
  </option>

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
      <!-- the road stage: ctrl = road velocity, act = plate height z_r (integrator); no force -->
      <default class="road">
        <general dyntype="integrator" gaintype="fixed" gainprm="0" biastype="none"
                 gear="0 0 1 0 0 0" forcelimited="false"/>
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
      <!-- the ring's and the plate's collision geoms: they touch only through the pair below -->
      <default class="tyre_ring">
        <geom type="sphere" size="0.1" group="3" rgba="0.8 0.3 0.1 0.4"/>
        <pair condim="1" solimp="0.0001 0.0001 0.001 0.5 2" margin="0" gap="0"/>
      </default>
      <default class="road_contact">
        <geom type="box" size="0.1 0.08 0.01" pos="0 0 -0.01" group="2" rgba="0.35 0.35 0.35 1"/>
      </default>
      <!-- the tyre's spring k_us and damper B_us: the tread relative to the unsprung mass, preloaded -->
      <default class="tread">
        <joint type="slide" axis="0 0 1" limited="false"/>
      </default>
    </default>
  </default>

  <worldbody>
    <geom name="rail" class="quanser_bench" type="box" size="0.01 0.01 0.3" pos="-0.12 0 0.3" rgba="0.6 0.6 0.6 1"/>
    <!-- the unsprung-mass centre at equilibrium (world frame) -->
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
        <geom name="tyre_visual" class="unsprung_visual" type="capsule" fromto="0 0 0 0 0 -0.088" size="0.012"/>
        <site name="tyre"/>
        <body name="tread">
          <joint name="tread" class="tread" stiffness="2500" damping="5" springref="-0.00963342"/>
          <inertial pos="0 0 0" mass="0.05" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre" class="tyre_ring"/>
        </body>
      </body>
    </body>
    <!-- the road plate: its top face is the body's origin, where the ring's contact carries the static load -->
    <body name="road" mocap="true" pos="0 0 0.10004914318519001" childclass="quanser_bench">
      <geom name="road" class="road_contact"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre" class="tyre_ring" geom1="tyre" geom2="road" solref="-10000000.0 -632.4555320336759"/>
  </contact>

  <actuator>
    <general name="road" class="road" site="tyre" refsite="road_ref"/>
    <general name="strut" class="strut" joint="travel"/>
  </actuator>

  <!-- what the loop records of the tyre: the ring's contact force on the plate (net, world frame),
       the unsprung-mass centre's height over its equilibrium, and the tread spring's compression -->
  <sensor>
    <contact name="tyre_force" geom1="tyre" geom2="road" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height" objtype="site" objname="tyre" reftype="site" refname="road_ref"/>
    <jointpos name="tread" joint="tread"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0" qvel="0 0 0" act="0" ctrl="0 0"/>
  </keyframe>
</mujoco>
