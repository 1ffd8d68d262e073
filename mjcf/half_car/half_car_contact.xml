<!--
  Thesis 4-DOF half car on contact tyres (the "contact" tier; see README.md).

  The same car as half_car.xml, but each tyre is one MuJoCo contact between the
  sphere "tyre_<c>" on wheel <c> and the box "road_<c>" on a mocap body, which
  is that corner's road: its height is the road input (model.set_controls
  moves it).  Nominal values of suspension_sim/parameters.py;
  suspension_sim.model.build_spec(..., PhysicsOptions(tyre="contact")) sets
  them again, and tests/test_model.py holds this file equal to that model.

  Contact parameters (the default class "tyre_contact", and <option>):
  solref  = "-K_p/M_w -0": direct stiffness per unit wheel mass.  With the
            exact inverse mass the contact force is M_w k r, so k = K_p/M_w.
  solimp  = "0.0001 0.0001 ...": constant impedance d = 1e-4, MuJoCo's
            smallest.  It adds a virtual mass d/(1-d) M_w on the wheel's other
            forces, so each wheel's mass here is (1 - d) M_w, and the wheel
            then moves as on the point tyre.  Each road sits at its static
            deflection (corner load + (1 - d) M_w g) / K_p: the keyframe is at rest.
  diagexact: the solver's own approximate inverse mass would make the tyres stiffer.
  condim  = 1: frictionless, vertical forces only (this tier does not roll).
  margin  = 0: no force before touching; an airborne wheel carries exactly 0.
  The tyre spheres (radius 0.55 m) are centred on the wheel bodies, which
  sit at the body's centre-of-mass height, so their bottoms are at the drawn
  wheels' bottoms.

  Axes: x forward, y left, z up.  Joint zero is the static equilibrium.
  heave      : body centre-of-mass vertical displacement y_c (m)
  pitch      : rotation about +y (rad); positive lowers the front = thesis psi
  travel_d/t : front/rear wheel displacement relative to the body along body z (m)
  The wheel bodies sit at the body CoM height in the kinematic chain (so the
  wheels move vertically in the linear limit and add no pitch inertia); the
  wheel geoms are drawn lower, visual only.
-->
<mujoco model="half_car_contact">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag diagexact="enable"/>
  </option>

  <default>
    <default class="half_car">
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
        <geom type="cylinder" size="0.25 0.1" pos="0 0 -0.3" quat="0.7071068 0.7071068 0 0" rgba="0.1 0.1 0.1 1"/>
      </default>
      <!-- the tyres' and the roads' collision geoms: they touch only through the pairs below -->
      <default class="tyre_contact">
        <geom type="sphere" size="0.55" group="3" rgba="0.8 0.3 0.1 0.4"/>
        <pair condim="1" solimp="0.0001 0.0001 0.001 0.5 2" margin="0" gap="0"/>
      </default>
      <default class="road_contact">
        <geom type="box" pos="0 0 -0.05" group="2" rgba="0.35 0.35 0.35 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- wheel centres at equilibrium (world frame) -->
    <site name="road_ref_d" class="half_car" pos="1.1 0 0.55"/>
    <site name="road_ref_t" class="half_car" pos="-1.6 0 0.55"/>
    <body name="body" pos="0 0 0.55" childclass="half_car">
      <joint name="heave" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="640" diaginertia="2300 2300 2300"/>
      <geom name="body" class="body_visual" type="box" pos="-0.25 0 0" size="1.75 0.4 0.1"/>
      <body name="wheel_d" pos="1.1 0 0">
        <joint name="travel_d" class="travel"/>
        <inertial pos="0 0 0" mass="28.577142" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_d" class="wheel_visual"/>
        <geom name="tyre_d" class="tyre_contact"/>
        <site name="tyre_d"/>
      </body>
      <body name="wheel_t" pos="-1.6 0 0">
        <joint name="travel_t" class="travel"/>
        <inertial pos="0 0 0" mass="28.577142" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_t" class="wheel_visual"/>
        <geom name="tyre_t" class="tyre_contact"/>
        <site name="tyre_t"/>
      </body>
    </body>
    <!-- the roads: each top face is its body's origin, at the static deflection below the tyre -->
    <body name="road_d" mocap="true" childclass="half_car" pos="1.1 0 0.025663085929142616">
      <geom name="road_d" class="road_contact" size="0.3 0.2 0.05"/>
    </body>
    <body name="road_t" mocap="true" childclass="half_car" pos="-1.6 0 0.01820531385302545">
      <geom name="road_t" class="road_contact" size="0.3 0.2 0.05"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre_d" class="tyre_contact" geom1="tyre_d" geom2="road_d" solref="-5454.863540937719 -0"/>
    <pair name="tyre_t" class="tyre_contact" geom1="tyre_t" geom2="road_t" solref="-5454.863540937719 -0"/>
  </contact>

  <actuator>
    <general name="strut_d" class="strut" joint="travel_d"/>
    <general name="strut_t" class="strut" joint="travel_t"/>
  </actuator>

  <!-- what the loop records of each tyre: its contact force on the road (net, world frame), the
       wheel centre's height over its equilibrium (the point tyre's actuator length), and the wheel's
       acceleration, for the contact's share of the virtual mass (suspension_sim/tyres.py) -->
  <sensor>
    <contact name="tyre_force_d" geom1="tyre_d" geom2="road_d" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_t" geom1="tyre_t" geom2="road_t" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height_d" objtype="site" objname="tyre_d" reftype="site" refname="road_ref_d"/>
    <framepos name="wheel_height_t" objtype="site" objname="tyre_t" reftype="site" refname="road_ref_t"/>
    <accelerometer name="wheel_acc_d" site="tyre_d"/>
    <accelerometer name="wheel_acc_t" site="tyre_t"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0 0" qvel="0 0 0 0" ctrl="3720.5333333333338 2557.8666666666672"/>
  </keyframe>
</mujoco>
