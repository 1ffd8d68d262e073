<!--
  Quanser active-suspension bench on a contact tyre (the "contact" tier; see README.md).

  The same bench as quanser_bench.xml, but the tyre's spring k_us and damper
  B_us are one MuJoCo contact between the sphere "tyre" under the unsprung
  mass and the road plate, a mocap body.  The road velocity is still the
  ctrl of "road" (an integrator whose activation is the plate height z_r; it
  applies no force) and of "road_damper" (B_us dz_r, which the contact cannot
  see on a mocap plate); suspension_sim.model.step moves the plate to z_r
  before each physics step.  Nominal values of suspension_sim/parameters.py
  ("quanser-bench"); tests/test_model.py holds this file equal to the model
  build_spec(..., PhysicsOptions(tyre="contact")) makes.

  Contact parameters (the default class "tyre_contact", and <option>), as in
  the thesis models' contact files:
  solref  = "-k_us/M_us -B_us/M_us": direct stiffness and damping per unit
            wheel mass (the contact force is M_us (k r + b r')).
  solimp  = "0.0001 0.0001 ...": constant impedance d = 1e-4, MuJoCo's
            smallest.  It adds a virtual mass d/(1-d) M_us on the wheel's
            other forces, so the unsprung mass is (1 - d) M_us here; the
            plate sits at the static deflection ((M_s + (1 - d) M_us) g) / k_us.
  diagexact: the exact inverse mass, without which the tyre is too stiff.
  condim  = 1, margin = 0: a vertical force only, exactly 0 when airborne.
-->
<mujoco model="quanser_bench_contact">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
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
      <!-- tyre damping on the road velocity: force = B_us ctrl (same ctrl as the road) -->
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
      <!-- the tyre's and the plate's collision geoms: they touch only through the pair below -->
      <default class="tyre_contact">
        <geom type="sphere" group="3" rgba="0.8 0.3 0.1 0.4"/>
        <pair condim="1" solimp="0.0001 0.0001 0.001 0.5 2" margin="0" gap="0"/>
      </default>
      <default class="road_contact">
        <geom type="box" size="0.1 0.08 0.01" pos="0 0 -0.01" group="2" rgba="0.35 0.35 0.35 1"/>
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
        <inertial pos="0 0 0" mass="0.9999" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="unsprung" class="unsprung_visual" type="box" size="0.08 0.06 0.02"/>
        <geom name="spring" class="sprung_visual" type="capsule" fromto="0 0 0 0 0 0.2" size="0.008"/>
        <geom name="tyre_visual" class="unsprung_visual" type="capsule" fromto="0 0 0 0 0 -0.088" size="0.012"/>
        <geom name="tyre" class="tyre_contact" size="0.1"/>
        <site name="tyre"/>
      </body>
    </body>
    <!-- the road plate: its top face is the body's origin, at the static deflection below the tyre -->
    <body name="road" mocap="true" pos="0 0 0.1096330276" childclass="quanser_bench">
      <geom name="road" class="road_contact"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre" class="tyre_contact" geom1="tyre" geom2="road" solref="-2500 -5"/>
  </contact>

  <actuator>
    <general name="road" class="road" site="tyre" refsite="road_ref"/>
    <general name="road_damper" class="road_damper" site="tyre" refsite="road_ref" gainprm="5"/>
    <general name="strut" class="strut" joint="travel"/>
  </actuator>

  <!-- what the loop records of each tyre: its contact force on the road (net, world frame), the
       wheel centre's height over its equilibrium (the point tyre's actuator length), and the wheel's
       acceleration, for the contact's share of the virtual mass (suspension_sim/tyres.py) -->
  <sensor>
    <contact name="tyre_force" geom1="tyre" geom2="road" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height" objtype="site" objname="tyre" reftype="site" refname="road_ref"/>
    <accelerometer name="wheel_acc" site="tyre"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0" qvel="0 0" act="0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
