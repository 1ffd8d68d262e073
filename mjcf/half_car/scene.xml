<mujoco model="half_car scene">
  <include file="half_car.xml"/>

  <statistic center="0 0 0.4" extent="3"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-15"/>
  </visual>

  <asset>
    <!-- a small gradient: MuJoCo builds it at every compile and to_xml (46 ms each at 512x3072, 1 ms here) -->
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="64" height="384"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
    <material name="road" rgba="0.35 0.35 0.35 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- visual only: the tyre is an actuator, nothing collides -->
    <geom name="floor" size="0 0 0.05" pos="0 0 -0.05" type="plane" material="groundplane"
          contype="0" conaffinity="0"/>
    <!-- road patches under the wheels; model.sync_road_visual() moves them to the road heights -->
    <body name="road_d" mocap="true" pos="1.1 0 0">
      <geom name="road_d" type="box" size="0.3 0.2 0.005" pos="0 0 -0.005" material="road"
            contype="0" conaffinity="0" density="0"/>
    </body>
    <body name="road_t" mocap="true" pos="-1.6 0 0">
      <geom name="road_t" type="box" size="0.3 0.2 0.005" pos="0 0 -0.005" material="road"
            contype="0" conaffinity="0" density="0"/>
    </body>
  </worldbody>
</mujoco>
