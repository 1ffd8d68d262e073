<!--
  Thesis 2-DOF quarter car on a contact tyre (the "contact" tier; see README.md).

  The same car as quarter_car.xml, but the tyre is one MuJoCo contact between
  the sphere "tyre" on the wheel and the box "road" on a mocap body, which is
  the road: its height is the road input (model.set_controls moves it).
  Nominal values of suspension_sim/parameters.py ("thesis-quarter");
  suspension_sim.model.build_spec(..., PhysicsOptions(tyre="contact")) sets
  them again, and tests/test_model.py holds this file equal to that model.

  Contact parameters (the default class "tyre_contact", and <option>):
  solref  = "-K_p/M_s -B/M_s": direct stiffness and damping.  With the exact
            inverse mass the contact force is M_s (k r + b r'), so k = K_p/M_s
            gives K_p per metre of penetration.
  solimp  = "0.0001 0.0001 ...": constant impedance d = 1e-4, MuJoCo's
            smallest.  The contact also carries d times the wheel's other
            forces (a virtual mass d/(1-d) M_s on them); d = 1e-4 keeps that
            below the validation tolerance.  The road sits at the static
            deflection (1 - d) F_static / K_p, so the keyframe is at rest.
  diagexact: the solver's own approximate inverse mass would make the tyre
            about 3x too stiff.
  condim  = 1: frictionless, a vertical force only (this tier does not roll).
  margin  = 0: no force before touching; an airborne wheel carries exactly 0.

  Joint zero is the static equilibrium (keyframe "equilibrium").
  heave  : body vertical displacement from equilibrium (m)
  travel : wheel displacement relative to the body, along the body z axis (m)
-->
<mujoco model="quarter_car_contact">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag diagexact="enable"/>
  </option>

  <default>
    <default class="quarter_car">
      <geom contype="0" conaffinity="0" density="0" group="2"/>
      <site group="4" size="0.01"/>
      <default class="travel">
        <joint type="slide" axis="0 0 1" limited="true" range="-0.08 0.08"
               solreflimit="0.02 1" solimplimit="0.9 0.95 0.001"/>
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
      <!-- the tyre's and the road's collision geoms: they touch only through the pair below -->
      <default class="tyre_contact">
        <geom type="sphere" group="3" rgba="0.8 0.3 0.1 0.4"/>
        <pair condim="1" solimp="0.0001 0.0001 0.001 0.5 2" margin="0" gap="0"/>
      </default>
      <default class="road_contact">
        <geom type="box" size="0.3 0.2 0.05" pos="0 0 -0.05" group="2" rgba="0.35 0.35 0.35 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- the wheel centre at equilibrium (world frame); z is 0.55 - 0.3 in floating point -->
    <site name="road_ref" class="quarter_car" pos="0 0 0.25000000000000006"/>
    <body name="body" pos="0 0 0.55" childclass="quarter_car">
      <joint name="heave" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="288.9" diaginertia="1 1 1"/>
      <geom name="body" class="body_visual" type="box" size="0.25 0.25 0.08"/>
      <body name="wheel" pos="0 0 -0.3">
        <joint name="travel" class="travel"/>
        <inertial pos="0 0 0" mass="28.577142" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel" class="wheel_visual" type="cylinder" size="0.25 0.1" quat="0.7071068 0.7071068 0 0"/>
        <geom name="strut" class="body_visual" type="capsule" fromto="0 0 0 0 0 0.3" size="0.02"/>
        <geom name="tyre" class="tyre_contact" size="0.25"/>
        <site name="tyre"/>
      </body>
    </body>
    <!-- the road: its top face is the body's origin, at the static deflection below the tyre -->
    <body name="road" mocap="true" pos="0 0 0.019977233887235463" childclass="quarter_car">
      <geom name="road" class="road_contact"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre" class="tyre_contact" geom1="tyre" geom2="road" solref="-5454.863540937719 -0"/>
  </contact>

  <actuator>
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
    <key name="equilibrium" qpos="0 0" qvel="0 0" ctrl="2834.109"/>
  </keyframe>
</mujoco>
