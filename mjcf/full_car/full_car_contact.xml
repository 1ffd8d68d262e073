<!--
  Thesis 7-DOF full car on contact tyres (the "contact" tier; see README.md).

  The same car as full_car.xml, but each tyre is one MuJoCo contact between the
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
<mujoco model="full_car_contact">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag diagexact="enable"/>
  </option>

  <default>
    <default class="full_car">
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
        <geom type="cylinder" size="0.3 0.1" pos="0 0 -0.25" quat="0.7071068 0.7071068 0 0" rgba="0.1 0.1 0.1 1"/>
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
        <inertial pos="0 0 0" mass="39.996" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_de" class="wheel_visual"/>
        <geom name="tyre_de" class="tyre_contact"/>
        <site name="tyre_de"/>
      </body>
      <body name="wheel_dd" pos="1.1 -0.75 0">
        <joint name="travel_dd" class="travel"/>
        <inertial pos="0 0 0" mass="39.996" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_dd" class="wheel_visual"/>
        <geom name="tyre_dd" class="tyre_contact"/>
        <site name="tyre_dd"/>
      </body>
      <body name="wheel_te" pos="-1.8 0.75 0">
        <joint name="travel_te" class="travel"/>
        <inertial pos="0 0 0" mass="35.49645" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_te" class="wheel_visual"/>
        <geom name="tyre_te" class="tyre_contact"/>
        <site name="tyre_te"/>
      </body>
      <body name="wheel_td" pos="-1.8 -0.75 0">
        <joint name="travel_td" class="travel"/>
        <inertial pos="0 0 0" mass="35.49645" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_td" class="wheel_visual"/>
        <geom name="tyre_td" class="tyre_contact"/>
        <site name="tyre_td"/>
      </body>
    </body>
    <!-- the roads: each top face is its body's origin, at the static deflection below the tyre -->
    <body name="road_de" mocap="true" childclass="full_car" pos="1.1 0.75 0.027562994801061006">
      <geom name="road_de" class="road_contact" size="0.35 0.15 0.05"/>
    </body>
    <body name="road_dd" mocap="true" childclass="full_car" pos="1.1 -0.75 0.027562994801061006">
      <geom name="road_dd" class="road_contact" size="0.35 0.15 0.05"/>
    </body>
    <body name="road_te" mocap="true" childclass="full_car" pos="-1.8 0.75 0.017461967788682583">
      <geom name="road_te" class="road_contact" size="0.35 0.15 0.05"/>
    </body>
    <body name="road_td" mocap="true" childclass="full_car" pos="-1.8 -0.75 0.017461967788682583">
      <geom name="road_td" class="road_contact" size="0.35 0.15 0.05"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre_de" class="tyre_contact" geom1="tyre_de" geom2="road_de" solref="-4387.5 -0"/>
    <pair name="tyre_dd" class="tyre_contact" geom1="tyre_dd" geom2="road_dd" solref="-4387.5 -0"/>
    <pair name="tyre_te" class="tyre_contact" geom1="tyre_te" geom2="road_te" solref="-4943.661971830986 -0"/>
    <pair name="tyre_td" class="tyre_contact" geom1="tyre_td" geom2="road_td" solref="-4943.661971830986 -0"/>
  </contact>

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
    <general name="strut_de" class="strut" joint="travel_de"/>
    <general name="strut_dd" class="strut" joint="travel_dd"/>
    <general name="strut_te" class="strut" joint="travel_te"/>
    <general name="strut_td" class="strut" joint="travel_td"/>
  </actuator>

  <!-- what the loop records of each tyre: its contact force on the road (net, world frame), the
       wheel centre's height over its equilibrium (the point tyre's actuator length), and the wheel's
       acceleration, for the contact's share of the virtual mass (suspension_sim/tyres.py) -->
  <sensor>
    <contact name="tyre_force_de" geom1="tyre_de" geom2="road_de" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_dd" geom1="tyre_dd" geom2="road_dd" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_te" geom1="tyre_te" geom2="road_te" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_td" geom1="tyre_td" geom2="road_td" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height_de" objtype="site" objname="tyre_de" reftype="site" refname="road_ref_de"/>
    <framepos name="wheel_height_dd" objtype="site" objname="tyre_dd" reftype="site" refname="road_ref_dd"/>
    <framepos name="wheel_height_te" objtype="site" objname="tyre_te" reftype="site" refname="road_ref_te"/>
    <framepos name="wheel_height_td" objtype="site" objname="tyre_td" reftype="site" refname="road_ref_td"/>
    <accelerometer name="wheel_acc_de" site="tyre_de"/>
    <accelerometer name="wheel_acc_dd" site="tyre_dd"/>
    <accelerometer name="wheel_acc_te" site="tyre_te"/>
    <accelerometer name="wheel_acc_td" site="tyre_td"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0 0 0 0 0" qvel="0 0 0 0 0 0 0" ctrl="4444.944827586206 4444.944827586206 2716.3551724137933 2716.3551724137933"/>
  </keyframe>
</mujoco>
