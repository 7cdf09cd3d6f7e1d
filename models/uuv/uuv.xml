<!--
  uuv-mujoco: a torpedo-shaped unmanned underwater vehicle (Demim et al., ICINCO 2023).
  Frames: MuJoCo world is x north, y west, z up; the hull body is x forward, y port, z up.
  The hydrodynamic coefficients below use Fossen's NED/FRD convention and SI units.
  See README.md beside this file for every value and its source.
-->
<mujoco model="uuv">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- No gravity here: the buoyancy is rho V |g| with the scene's own gravity, so the hull is
       neutral in any scene (uuv_mujoco's paper runs set the paper's 9.8). -->
  <option timestep="0.01" integrator="RK4"/>

  <!-- The hydrodynamics (added mass, damping, buoyancy, restoring moment, current) as an
       engine plugin: `import mujoco` loads it once uuv-mujoco is installed. Its config:
       restoring = auto | literal | stable, numeric_prefix (hydro_), surge_actuator
       (surge_force), current ("0 0 0", NED m/s; per MjData in plugin_state[0:3]). -->
  <extension>
    <plugin plugin="uuv.hydrodynamics">
      <instance name="hydrodynamics"/>
    </plugin>
  </extension>

  <default>
    <default class="uuv">
      <default class="visual">
        <geom type="mesh" group="2" contype="0" conaffinity="0" density="0" material="hull"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" density="0" rgba="0.5 0.5 0.5 0.3"/>
      </default>
      <site group="4" size="0.02"/>
    </default>
  </default>

  <asset>
    <mesh name="hull" file="hull.stl"/>
    <material name="hull" rgba="0.96 0.70 0.10 1" specular="0.4" shininess="0.5"/>
  </asset>

  <custom>
    <!-- Fossen order [surge sway heave roll pitch yaw]; rigid body plus added mass. -->
    <numeric name="hydro_mass_total" data="215 255 255 3.2 80 80"/>
    <!-- Linear damping Xu Yv Zw Kp Mq Nr [kg/s, kg m^2/s]. -->
    <numeric name="hydro_damping_linear" data="70 100 100 10 50 50"/>
    <!-- Quadratic damping Xuu Yvv Zww Kpp Mqq Nrr [kg/m, kg m^2]. -->
    <numeric name="hydro_damping_quadratic" data="100 200 200 10 100 100"/>
    <!-- Water density [kg/m^3] and displaced volume (185/1025) [m^3]: B = rho |g| V with the
         model's gravity, W = m |g|; neutral (W = B = 1813 N at the paper's g = 9.8). -->
    <numeric name="hydro_density" data="1025"/>
    <numeric name="hydro_volume" data="0.18048780487804877"/>
    <!-- Centre of gravity and of buoyancy below the body origin, paper's values [m]. -->
    <numeric name="hydro_z_gravity" data="0.01"/>
    <numeric name="hydro_z_buoyancy" data="0.01"/>
    <!-- Stable variant: centre of gravity this far below the centre of buoyancy [m]. -->
    <numeric name="hydro_stable_bg" data="0.01"/>
  </custom>

  <worldbody>
    <body name="hull" childclass="uuv">
      <freejoint name="root"/>
      <plugin instance="hydrodynamics"/>
      <!-- Rigid inertia 3.2 40 40 plus the rotational added inertia 0 40 40: added inertia
           of this form moves exactly like rigid inertia (see README.md). -->
      <inertial pos="0 0 0" mass="185" diaginertia="3.2 80 80"/>
      <geom name="hull_visual" class="visual" mesh="hull"/>
      <geom name="hull_collision" class="collision" size="0.195" fromto="-0.7397 0 0 0.8704 0 0"/>
      <site name="centre_of_buoyancy" pos="0 0 0"/>
      <site name="thruster" pos="-1.0 0 0"/>
      <!-- Navigation sensors (uuv_mujoco.sensors): the IMU at the body origin, axes along
           the hull's; the DVL on the underside, a little forward, inside the hull. -->
      <site name="imu" pos="0 0 0"/>
      <site name="dvl" pos="0.45 0 -0.15"/>
      <!-- The forward-looking sonar (uuv_mujoco.perception.sonar): in the nose, looking ahead. -->
      <site name="sonar" pos="0.9 0 0"/>
      <camera name="chase" mode="trackcom" pos="-6 0 1.5" xyaxes="0 -1 0 0.24 0 1"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Positive surge force drives the hull forward. -->
    <motor name="surge_force" site="thruster" gear="1 0 0 0 0 0" ctrlrange="-800 800"/>
    <!-- Body y is port, so a torque about -y is a nose-up (positive Fossen) pitch torque. -->
    <motor name="pitch_torque" site="centre_of_buoyancy" gear="0 0 0 0 -1 0" ctrlrange="-200 200"/>
    <!-- Body z is up, so a torque about -z turns to starboard (positive Fossen yaw). -->
    <motor name="yaw_torque" site="centre_of_buoyancy" gear="0 0 0 0 0 -1" ctrlrange="-200 200"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="centre_of_buoyancy"/>
    <framequat name="orientation" objtype="site" objname="centre_of_buoyancy"/>
    <velocimeter name="body_linear_velocity" site="centre_of_buoyancy"/>
    <gyro name="body_angular_velocity" site="centre_of_buoyancy"/>
    <!-- Raw IMU readings in the hull frame (x fwd, y port, z up); sensordata is computed
         at the start of mj_step, so after mj_step it is one physics step old. -->
    <accelerometer name="imu_accelerometer" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 -5 1 0 0 0"/>
  </keyframe>
</mujoco>
