<!--
  Thesis 4-DOF half car on ring tyres over heightfield roads (the "ring" tier; see README.md).

  The same car as half_car.xml, but each tyre's spring K_p is the joint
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
<mujoco model="half_car_ring">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0002" integrator="RK4" gravity="0 0 -9.81">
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
    <hfield name="road_d" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
    <hfield name="road_t" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
  </asset>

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
        <inertial pos="0 0 0" mass="28.58" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_d" class="wheel_visual"/>
        <body name="tread_d">
          <joint name="tread_d" class="tread" stiffness="155900.0" springref="-0.025663265768655123"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre_d" class="tyre_ring"/>
        </body>
        <site name="tyre_d"/>
      </body>
      <body name="wheel_t" pos="-1.6 0 0">
        <joint name="travel_t" class="travel"/>
        <inertial pos="0 0 0" mass="28.58" diaginertia="1e-9 1e-9 1e-9"/>
        <geom name="wheel_t" class="wheel_visual"/>
        <body name="tread_t">
          <joint name="tread_t" class="tread" stiffness="155900.0" springref="-0.018205493692537954"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre_t" class="tyre_ring"/>
        </body>
        <site name="tyre_t"/>
      </body>
    </body>
    <!-- the roads: heightfields moved under the car; their zero height at the rings' static contacts -->
    <body name="road_d" mocap="true" childclass="half_car" pos="1.1 0 0.30012893268415924">
      <geom name="road_d" type="hfield" hfield="road_d" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
    <body name="road_t" mocap="true" childclass="half_car" pos="-1.6 0 0.30009164755230994">
      <geom name="road_t" type="hfield" hfield="road_t" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre_d" class="tyre_ring" geom1="tyre_d" geom2="road_d" solref="-7795000.0 -558.3905443325488"/>
    <pair name="tyre_t" class="tyre_ring" geom1="tyre_t" geom2="road_t" solref="-7795000.0 -558.3905443325488"/>
  </contact>

  <actuator>
    <general name="strut_d" class="strut" joint="travel_d"/>
    <general name="strut_t" class="strut" joint="travel_t"/>
  </actuator>

  <!-- what the loop records of each tyre: its ring's contact force on the road (net, world frame),
       the wheel centre's height over its equilibrium, and the tread spring's compression -->
  <sensor>
    <contact name="tyre_force_d" geom1="tyre_d" geom2="road_d" data="force" reduce="netforce" num="1"/>
    <contact name="tyre_force_t" geom1="tyre_t" geom2="road_t" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height_d" objtype="site" objname="tyre_d" reftype="site" refname="road_ref_d"/>
    <framepos name="wheel_height_t" objtype="site" objname="tyre_t" reftype="site" refname="road_ref_t"/>
    <jointpos name="tread_d" joint="tread_d"/>
    <jointpos name="tread_t" joint="tread_t"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0 0 0" qvel="0 0 0 0" ctrl="3720.5333333333338 2557.8666666666672"/>
  </keyframe>
</mujoco>
