<!--
  uuv-mujoco: the paper's UUV (Demim et al., ICINCO 2023; uuv.xml beside this file) as one
  parameter set of the general Fossen-form plugin uuv.fossen (the REMUS 100's). Same hull,
  inertia, actuators and sensors as uuv.xml; the plugin swapped. The default paper runs stay
  on uuv.xml (uuv.hydrodynamics). Every fossen_* value below is derived from uuv.xml's
  numerics by uuv_mujoco/vehicle/paper_fossen.py (fossen_numerics), and
  tests/test_paper_uuv_fossen.py checks this file against it and both plugins against each
  other (README.md, "The paper's UUV as a Fossen parameter set").
  It is uuv.xml's 6-DOF stable variant (CG 0.01 m below the CB, as restoring="auto").
  Frames: MuJoCo world x north, y west, z up; hull body x forward, y port, z up.
  Coefficients in Fossen's convention: body FRD, about the body origin CO, SI units.
-->
<mujoco model="uuv_fossen">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- No gravity here: the buoyancy is rho V |g| with the scene's own gravity, so the hull is
       neutral in any scene (uuv_mujoco's paper runs set the paper's 9.8). -->
  <option timestep="0.01" integrator="RK4"/>

  <!-- No fins, no propeller: the paper's vehicle takes its surge force and its pitch and yaw
       torques directly (the actuators below). -->
  <extension>
    <plugin plugin="uuv.fossen">
      <instance name="fossen">
        <config key="fins" value=""/>
        <config key="propeller" value="none"/>
      </instance>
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
    <!-- Water density [kg/m^3] and displaced volume 185/1025 [m^3]: B = rho V |g| = W. -->
    <numeric name="fossen_rho" data="1025"/>
    <numeric name="fossen_volume" data="0.18048780487804877"/>
    <!-- CO -> CB, FRD [m]. The CG stays at the body origin (as under uuv.hydrodynamics, whose
         M has no m S(r_G) coupling); the CB 0.01 m above it gives uuv.xml's restoring moment
         (z_G W - z_B B) = (0.02 W - 0.01 B) at any attitude. -->
    <numeric name="fossen_r_cb" data="0 0 -0.01"/>
    <!-- M_A about the CO, FRD: m11 - m, m22 - m, m33 - m (30, 70, 70); the rotational added
         inertia 0, 40, 40 of the model card's split, lumped into the body's diaginertia. -->
    <numeric name="fossen_added_mass" data="
      30 0 0 0 0 0
      0 70 0 0 0 0
      0 0 70 0 0 0
      0 0 0 0 0 0
      0 0 0 0 40 0
      0 0 0 0 0 40"/>
    <numeric name="fossen_lumped_inertia" data="0 40 40"/>
    <!-- Linear damping Xu Yv Zw Kp Mq Nr, no fade; quadratic Xuu Yvv Zww Kpp Mqq Nrr. -->
    <numeric name="fossen_damping_linear" data="70 100 100 10 50 50"/>
    <numeric name="fossen_damping_linear_fade" data="0 0 0 0 0 0"/>
    <numeric name="fossen_damping_quadratic" data="100 200 200 10 100 100"/>
    <!-- No hull lift or drag: a hull area of 0. length, diameter, area, C_d0, Oswald. -->
    <numeric name="fossen_hull" data="1.6101 0.39 0 0 1"/>
    <!-- No cross-flow drag: C_d 0 in sway and heave, one strip. -->
    <numeric name="fossen_crossflow" data="0 0 1"/>
  </custom>

  <worldbody>
    <body name="hull" childclass="uuv">
      <freejoint name="root"/>
      <plugin instance="fossen"/>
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
    <!-- Positive surge force drives the hull forward. uuv.fossen's added-mass solve sees no
         actuator force (uuv.hydrodynamics feeds this one into its own), so the surge added
         mass X_udot = 30 rides on the gear: m / m11 = 185 / 215. paper_fossen.surge_gear; 1
         when the armature carries X_udot (model.build_vehicle's 6-DOF set-up). -->
    <motor name="surge_force" site="thruster" gear="0.8604651162790697 0 0 0 0 0" ctrlrange="-800 800"/>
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
