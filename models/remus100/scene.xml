<mujoco model="remus100 scene">
  <include file="remus100.xml"/>

  <!-- MuJoCo's default gravity, 0 0 -9.81 (PVS's g): the plugin's buoyancy follows it. -->
  <statistic center="0 0 -5" extent="4"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.05 0.25 0.35 1"/>
    <global azimuth="150" elevation="-20"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.1 0.4 0.55" rgb2="0 0.05 0.1" width="512" height="3072"/>
    <texture type="2d" name="sand" builtin="checker" mark="edge" rgb1="0.76 0.70 0.50"
      rgb2="0.70 0.64 0.45" markrgb="0.6 0.55 0.4" width="300" height="300"/>
    <material name="seabed" texture="sand" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <worldbody>
    <light pos="0 0 10" dir="0 0 -1" directional="true"/>
    <geom name="seabed" type="plane" size="0 0 0.5" pos="0 0 -20" material="seabed"/>
  </worldbody>
</mujoco>
