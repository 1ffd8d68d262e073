<!--
  Thesis 2-DOF quarter car on a ring tyre over a heightfield road (the "ring" tier; see README.md).

  The tyre's spring K_p is the joint "tread" between the wheel and a light
  tread body (a rigid ring of radius 0.25 m and mass m_t = 2 kg: the tread
  band, below the wheel, which keeps the thesis's unsprung mass M_s, so that
  on a road smooth at the ring's scale the wheel moves as on the point tyre,
  the ring's inertia showing only in the road's force); the ring touches the heightfield "road" through a hard
  contact, so it rolls over short obstacles as a rigid ring does (it
  envelopes them).  The road is a heightfield on a mocap body moved under the
  car along -x at the car's speed (model.set_road_position); its profile is
  written with model.set_road_profile.  Nominal values of
  suspension_sim/parameters.py on a flat road; build_spec(...,
  PhysicsOptions(tyre="ring")) sets them again, and tests/test_model.py
  holds this file equal to that model.

  Contact parameters (the default class "tyre_ring", and <option>):
  solref  = "-K_c/m_t -0.2 sqrt(K_c m_t)/m_t", K_c = 100 K_p per contact: the
            ring is 100x stiffer than the tyre (its compliance is 1% of the
            tyre's static deflection), damped at 0.1 of critical for one contact
            (the mocap road has no velocity: a contact climbing an edge looks
            separating to MuJoCo, and more damping lets the ring sink into it);
            stiffer would need a shorter physics step (the ring's mode is
            sqrt(n K_c/m_t) with n = 1-5 contacts on the grid).
  solimp  = "0.0001 0.0001 ...": constant impedance, as in the contact tier:
            no virtual mass on the light ring.
  diagexact: the exact inverse mass, so K_c is the stiffness per contact.
  condim  = 1, margin = 0: frictionless (the ring does not spin), exactly 0
            force when airborne.
  geom    : the ring is a sphere: on a road that is the same across the lane
            its section in the x-z plane is the ring, and its heightfield
            collision costs about half a cylinder's.
  hfield  : the road along x, 2 rows across; size and columns are the road
            length and grid (PhysicsOptions.road_grid, 0.02 m by default).
-->
<mujoco model="quarter_car_ring">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0002" integrator="RK4" gravity="0 0 -9.81">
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
      <!-- the ring's and the road's collision geoms: they touch only through the pair below -->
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
    <hfield name="road" nrow="2" ncol="3001" size="30 0.3 0.1 0.1"/>
  </asset>

  <worldbody>
    <!-- the wheel centre at equilibrium (world frame); z is 0.55 - 0.3 in floating point -->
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
        <body name="tread">
          <joint name="tread" class="tread" stiffness="155900.0" springref="-0.019977413726747915"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1e-3 1e-3 1e-3"/>
          <geom name="tyre" class="tyre_ring"/>
        </body>
      </body>
    </body>
    <!-- the road: a heightfield moved under the car; its zero height at the ring's static contact -->
    <body name="road" mocap="true" pos="0 0 0.00010050626652096162" childclass="quarter_car">
      <geom name="road" type="hfield" hfield="road" group="2" rgba="0.35 0.35 0.35 1"/>
    </body>
  </worldbody>

  <contact>
    <pair name="tyre" class="tyre_ring" geom1="tyre" geom2="road" solref="-7795000.0 -558.3905443325488"/>
  </contact>

  <actuator>
    <general name="strut" class="strut" joint="travel"/>
  </actuator>

  <!-- what the loop records of the tyre: the ring's contact force on the road (net, world frame),
       the wheel centre's height over its equilibrium, and the tread spring's compression -->
  <sensor>
    <contact name="tyre_force" geom1="tyre" geom2="road" data="force" reduce="netforce" num="1"/>
    <framepos name="wheel_height" objtype="site" objname="tyre" reftype="site" refname="road_ref"/>
    <jointpos name="tread" joint="tread"/>
  </sensor>

  <keyframe>
    <key name="equilibrium" qpos="0 0" qvel="0 0" ctrl="2834.109"/>
  </keyframe>
</mujoco>
