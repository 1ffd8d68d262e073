<mujoco model="full_car_contact scene">
  <include file="full_car_contact.xml"/>

  <statistic center="0 0 0.4" extent="4"/>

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
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- visual only: the tyres touch the roads (full_car_contact.xml), not the floor -->
    <geom name="floor" size="0 0 0.05" pos="0 0 -0.1" type="plane" material="groundplane"
          contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
