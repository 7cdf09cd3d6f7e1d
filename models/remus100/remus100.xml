<!--
  uuv-mujoco: the REMUS 100 AUV as T. I. Fossen publishes it in PythonVehicleSimulator
  (PVS, vehicles/remus100.py, commit c717e07), from Prestero (2001) and Allen et al. (2000).
  Frames: MuJoCo world x north, y west, z up; the hull body x forward, y port, z up (FLU).
  The coefficients are in Fossen's convention: body FRD, about the body origin CO (the
  middle of the hull), SI units, radians. README.md beside this file gives every value and
  its source. MuJoCo carries the rigid body (mass, inertia about the CG, gravity, C_RB);
  the uuv.fossen engine plugin adds everything hydrodynamic.
-->
<mujoco model="remus100">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>

  <!-- No gravity here: the plugin's buoyancy is rho V |g| with the scene's own gravity. -->
  <option timestep="0.01" integrator="RK4"/>

  <!-- Config: numeric_prefix (<p>fossen_), fins (the fin names: each reads numeric
       <prefix>fin_<name> and the activation of actuator <p><name>), propeller (the
       shaft-speed actuator, "none" for no propeller). -->
  <extension>
    <plugin plugin="uuv.fossen">
      <instance name="fossen">
        <config key="fins" value="rudder stern"/>
        <config key="propeller" value="propeller"/>
      </instance>
    </plugin>
    <!-- The fins' rate limit (MuJoCo's filter has none): act_dot held inside +-max_rate
         [rad/s]. PVS has no rate limit, hence inf; a real servo would set one. -->
    <plugin plugin="uuv.servo">
      <instance name="fin_rate">
        <config key="max_rate" value="inf"/>
      </instance>
    </plugin>
  </extension>

  <default>
    <default class="remus100">
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="hull"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" density="0" rgba="0.5 0.5 0.5 0.3"/>
      </default>
      <default class="shaft">
        <!-- A first-order lag towards the command (dynprm = T), the speed clamped at
             actrange; the thrust is the plugin's, so the actuator's own gain is 0. -->
        <general dyntype="filter" gainprm="0" biasprm="0 0 0" actlimited="true"/>
      </default>
      <site group="4" size="0.01"/>
    </default>
  </default>

  <asset>
    <mesh name="hull" file="hull.stl"/>
    <material name="hull" rgba="0.95 0.85 0.15 1" specular="0.4" shininess="0.5"/>
    <material name="fin" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <custom>
    <!-- Water density [kg/m^3] and displaced volume [m^3]: B = rho V |g| = W. -->
    <numeric name="fossen_rho" data="1026"/>
    <numeric name="fossen_volume" data="0.030243065278557742"/>
    <!-- CO -> centre of buoyancy, FRD [m]. -->
    <numeric name="fossen_r_cb" data="0 0 0"/>
    <!-- Added mass M_A about the CO, FRD, 6x6 row by row (Lamb's k-factors; roll 0.3 Ixx). -->
    <numeric name="fossen_added_mass" data="
      0.8389085933377652 0 0 0 0 0
      0 29.43763661573727 0 0 0 0
      0 0 29.43763661573727 0 0 0
      0 0 0 0.03360482392879167 0 0
      0 0 0 0 3.4262101147236135 0
      0 0 0 0 0 3.4262101147236135"/>
    <!-- The rotational added inertia already inside the body's diaginertia below. -->
    <numeric name="fossen_lumped_inertia" data="0.03360482392879167 3.4262101147236135 3.4262101147236135"/>
    <!-- C_A entries (i, j) dropped with their transposes, as PVS does: pairs, 0-based. -->
    <numeric name="fossen_added_coriolis_dropped" data="0 4  2 4  0 5  1 5"/>
    <!-- Linear damping X_u Y_v Z_w K_p M_q N_r [kg/s, kg m^2/s], its fade exp(-f U) [s/m],
         quadratic damping [kg/m, kg m^2]. -->
    <numeric name="fossen_damping_linear" data="1.5934146784569005 3.0233510795768757 3.0233510795768757 0.5885193649140638 10.787267243260233 7.453979431507365"/>
    <numeric name="fossen_damping_linear_fade" data="3 3 0 0 0 0"/>
    <numeric name="fossen_damping_quadratic" data="0 0 0 0 0 0"/>
    <!-- Hull: length, diameter [m], lift/drag reference area [m^2], C_d0, Oswald factor. -->
    <numeric name="fossen_hull" data="1.6 0.19 0.2128 0.05595961914206819 0.7"/>
    <!-- Cross-flow drag: 2-D C_d in sway, in heave; number of strips. -->
    <numeric name="fossen_crossflow" data="1.1977288343558283 0 20"/>
    <!-- Fins: area [m^2], C_L per rad, C_D per rad^2, centre of pressure (3, FRD, m),
         lift axis for +delta (3), span axis (3), stall angle [rad] (0: none). -->
    <numeric name="fossen_fin_rudder" data="0.0133 0.5 0.5  -0.8 0 0  0 -1 0  0 0 1  0"/>
    <numeric name="fossen_fin_stern" data="0.0133 0.7 0.7  -0.8 0 0  0 0 -1  0 1 0  0"/>
    <!-- Propeller: diameter [m], K_T(0), K_T(J_max), K_Q(0), K_Q(J_max), J_max, wake
         fraction w, thrust deduction t, roll-torque factor. -->
    <numeric name="fossen_propeller" data="0.14 0.4566 0.1798 0.07 0.0312 0.6632 0.05600000000000005 0.1 0.1"/>
  </custom>

  <worldbody>
    <body name="hull" childclass="remus100">
      <freejoint name="root"/>
      <plugin instance="fossen"/>
      <!-- Rigid body: PVS's spheroid of displaced water, CG 2 cm below the CO (FLU z -0.02).
           diaginertia = rigid (0.11202, 4.0278, 4.0278) + the rotational added inertia. -->
      <inertial pos="0 0 -0.02" mass="31.029384975800244"
                diaginertia="0.14562090369143055 7.453979431507365 7.453979431507365"/>
      <geom name="hull_visual" class="visual" type="mesh" mesh="hull"/>
      <geom name="hull_collision" class="collision" size="0.095" fromto="-0.705 0 0 0.705 0 0"/>
      <!-- The rudder and stern planes at the tail (visual only). -->
      <geom name="rudder_visual" class="visual" type="box" size="0.03 0.003 0.055" pos="-0.72 0 0" material="fin"/>
      <geom name="stern_visual" class="visual" type="box" size="0.03 0.055 0.003" pos="-0.72 0 0" material="fin"/>
      <site name="centre_of_buoyancy" pos="0 0 0"/>
      <site name="tail" pos="-0.8 0 0"/>
      <camera name="chase" mode="trackcom" pos="-4 0 1" xyaxes="0 -1 0 0.24 0 1"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Commands in rad and rpm, not clamped (PVS lags towards the raw command); the actual
         deflection (shaft speed) is clamped at 15 deg (1525 rpm) by actrange. The fins: MuJoCo's
         filter (T = 0.1 s) and the uuv.servo rate limit; zero force of their own. -->
    <plugin name="rudder" plugin="uuv.servo" instance="fin_rate" site="tail" dyntype="filter"
            dynprm="0.1" actlimited="true" actrange="-0.2617993877991494 0.2617993877991494"/>
    <plugin name="stern" plugin="uuv.servo" instance="fin_rate" site="tail" dyntype="filter"
            dynprm="0.1" actlimited="true" actrange="-0.2617993877991494 0.2617993877991494"/>
    <!-- The shaft: MuJoCo's filter alone (T = 1 s). -->
    <general name="propeller" class="shaft" site="tail" dynprm="1" actrange="-1525 1525"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="centre_of_buoyancy"/>
    <framequat name="orientation" objtype="site" objname="centre_of_buoyancy"/>
    <velocimeter name="body_linear_velocity" site="centre_of_buoyancy"/>
    <gyro name="body_angular_velocity" site="centre_of_buoyancy"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 -5 1 0 0 0"/>
  </keyframe>
</mujoco>
