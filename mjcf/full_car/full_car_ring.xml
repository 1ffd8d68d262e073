<!--
  Thesis 7-DOF full car on ring tyres over heightfield roads (the "ring" tier; see README.md).

  The same car as full_car.xml, but each tyre's spring K_p is the joint
  "tread_<c>" between wheel <c> and a tread body "tread_<c>": a rigid ring of
  radius 0.25 m and mass m_t = 2 kg (the tread band, below the wheel, which
  keeps the thesis's unsprung mass), centred on the wheel body: on the
  wheel's line of travel, at the body's centre-of-mass height, so that its
  road force acts where the point tyre's does (a ring drawn 0.3 m lower, at
  the drawn wheel, would add a pitch moment 0.3 m x sin(pitch) x load); the
  roads are therefore 0.3 m above the floor; the ring touches the heightfield "road_<c>" through a hard
  contact, so it rolls over short obstacles as a rigid ring does (it
  envelopes them).  Each road is a heightfield strip on a mocap body moved
  under the car along -x at the car's speed; each strip holds its wheel's own
  road (suspension_sim/tyres.py).  Nominal values of
  suspension_sim/parameters.py on flat roads; build_spec(...,
  PhysicsOptions(tyre="ring")) sets them again, and tests/test_model.py holds
  this file equal to that model.

  Contact parameters (the default class "tyre_ring", and <option>), as in
  quarter_car_ring.xml:
  solref  = "-K_c/m_t -0.2 sqrt(K_c m_t)/m_t", K_c = 100 K_p per contact: the
            ring's compliance is 1% of the tyre's static deflection per
            contact; damped at 0.1 of critical for one contact (a mocap road
            has no velocity: more damping lets the ring sink into an edge it
            climbs); stiffer needs a shorter physics step (the ring's mode is
            sqrt(n K_c/m_t), n = 1-5 contacts on the grid; 0.2 ms under RK4).
  solimp  = "0.0001 0.0001 ...": constant impedance: no virtual mass on the ring.
  diagexact: the exact inverse mass, so K_c is the stiffness per contact.
  condim  = 1, margin = 0: frictionless (the ring does not spin), exactly 0
            force when airborne.
  geom    : the ring is a sphere: on a road that is the same across the strip
            its section in the x-z plane is the ring.
  hfield  : each strip along x, 2 rows across; its length and columns are the
            run's road and PhysicsOptions.road_grid (0.02 m by default).
-->
<mujoco model="full_car_ring">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0002" integrator="RK4" gravity="0 0 -9.81">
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
      <!-- the rings' and the roads' collision geoms: they touch only through the pairs below -->
      <default class="tyre_ring">
        <geom type="sphere" size="0.25" group="3" rgba="0.8 0.3 0.1 0.4"/>
        <pair condim="1" solimp="0.0001 0.0001 0.001 0.5 2" margin="0" gap="0"/>
        <!-- PhysicsOptions(rolling=True) copies these into each pair (model._set_rolling; README):
             condim 3; friction 1e-5 across the road (MuJoCo's first tangent here: the thesis cars
             have no lateral tyre) and 1 along it (dry asphalt); solreffriction: the slip velocity
             decays at 2/0.002 = 1000 /s, stable under RK4 at 0.2 ms for up to 5 contacts.  The
             code sets cone = elliptic and impratio = (1e-5/1)^2 (the longitudinal tangent then as
             soft as an isotropic cone's) -->
        <default class="tyre_rolling">
          <pair condim="3" friction="1e-5 1 0.005 0.0001 0.0001" solreffriction="0.002 1"/>
        </default>
      </default>
      <!-- the tyre's spring K_p: the tread relative to the wheel, preloaded by the static load -->
      <default class="tread">
        <joint type="slide" axis="0 0 1" limited="false"/>
      </default>
    </default>
  </default>

  <asset>
    <!-- size: half length, half width, elevation of height 1, base depth (m) -->
    <hfield name="road_de" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
    <hfield name="road_dd" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
    <hfield name="road_te" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
    <hfield name="road_td" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
  </asset>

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
        <inertial pos="0 0 0" mass="40.0" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_de" class="wheel_visual"/>
        <body name="tread_de">
          <joint name="tread_de" class="tread" stiffness="175500.0" springref="-0.02756321839080459"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre_de" class="tyre_ring"/>
        </body>
        <site name="tyre_de"/>
      </body>
      <body name="wheel_dd" pos="1.1 -0.75 0">
        <joint name="travel_dd" class="travel"/>
        <inertial pos="0 0 0" mass="40.0" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_dd" class="wheel_visual"/>
        <body name="tread_dd">
          <joint name="tread_dd" class="tread" stiffness="175500.0" springref="-0.02756321839080459"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre_dd" class="tyre_ring"/>
        </body>
        <site name="tyre_dd"/>
      </body>
      <body name="wheel_te" pos="-1.8 0.75 0">
        <joint name="travel_te" class="travel"/>
        <inertial pos="0 0 0" mass="35.5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_te" class="wheel_visual"/>
        <body name="tread_te">
          <joint name="tread_te" class="tread" stiffness="175500.0" springref="-0.01746216622458002"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre_te" class="tyre_ring"/>
        </body>
        <site name="tyre_te"/>
      </body>
      <body name="wheel_td" pos="-1.8 -0.75 0">
        <joint name="travel_td" class="travel"/>
        <inertial pos="0 0 0" mass="35.5" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_td" class="wheel_visual"/>
        <body name="tread_td">
          <joint name="tread_td" class="tread" stiffness="175500.0" springref="-0.01746216622458002"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre_td" class="tyre_ring"/>
        </body>
        <site name="tyre_td"/>
      </body>
    </body>
    <!-- the roads: heightfields moved under the car; their zero height at the rings' static contacts -->
    <body name="road_de" mocap="true" childclass="full_car" pos="1.1 0.75 0.30013836122911414">
      <geom name="road_de" type="hfield" hfield="road_de" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
    <body name="road_dd" mocap="true" childclass="full_car" pos="1.1 -0.75 0.30013836122911414">
      <geom name="road_dd" type="hfield" hfield="road_dd" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
    <body name="road_te" mocap="true" childclass="full_car" pos="-1.8 0.75 0.30008786101850143">
      <geom name="road_te" type="hfield" hfield="road_te" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
    <body name="road_td" mocap="true" childclass="full_car" pos="-1.8 -0.75 0.30008786101850143">
      <geom name="road_td" type="hfield" hfield="road_td" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre_de" class="tyre_ring" geom1="tyre_de" geom2="road_de" solref="-8775000.0 -592.452529743945"/>
    <pair name="tyre_dd" class="tyre_ring" geom1="tyre_dd" geom2="road_dd" solref="-8775000.0 -592.452529743945"/>
    <pair name="tyre_te" class="tyre_ring" geom1="tyre_te" geom2="road_te" solref="-8775000.0 -592.452529743945"/>
    <pair name="tyre_td" class="tyre_ring" geom1="tyre_td" geom2="road_td" solref="-8775000.0 -592.452529743945"/>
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

  <!-- what the loop records of each tyre: its ring's contact force on the road (net, world frame),
       the wheel centre's height over its equilibrium, and the tread spring's compression -->
  <sensor>
    <contact name="tyre_force_de" geom1="tyre_de" geom2="road_de" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_dd" geom1="tyre_dd" geom2="road_dd" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_te" geom1="tyre_te" geom2="road_te" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_td" geom1="tyre_td" geom2="road_td" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height_de" objtype="site" objname="tyre_de" reftype="site" refname="road_ref_de"/>
    <framepos name="wheel_height_dd" objtype="site" objname="tyre_dd" reftype="site" refname="road_ref_dd"/>
    <framepos name="wheel_height_te" objtype="site" objname="tyre_te" reftype="site" refname="road_ref_te"/>
    <framepos name="wheel_height_td" objtype="site" objname="tyre_td" reftype="site" refname="road_ref_td"/>
    <jointpos name="tread_de" joint="tread_de"/>
    <jointpos name="tread_dd" joint="tread_dd"/>
    <jointpos name="tread_te" joint="tread_te"/>
    <jointpos name="tread_td" joint="tread_td"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0 0 0 0 0" qvel="0 0 0 0 0 0 0" ctrl="4444.944827586206 4444.944827586206 2716.3551724137933 2716.3551724137933"/>
  </keyframe>
</mujoco>
