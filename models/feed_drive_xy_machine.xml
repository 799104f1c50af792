<!--
  The machine model: the two-axis ball-screw X-Y table of models/feed_drive_xy.xml (the paper's
  Table 1 plant, same public names, same rigid-body values) with the dynamics a real feed drive has
  beyond eq. (3), each as a MuJoCo element to edit here. Sources and ranges: docs/model.md,
  "The machine model". Lumped Je, Be of the rigid part and L, Kmu come out as Table 1
  (python -m twin.run with its describe option prints them and the elements below).

  1. Axial compliance (screw, nut, bearings in series) between rotor and table: the fixed tendon
     screw<i> = x<i> - p/(2*pi)*rotor<i> has no equality; its stiffness and damping are the axial
     spring [N/m] and damper [N s/m]. Literature range 100-400 N/um, damping ratio 0.02-0.1.
       x1: 20 mm screw, 0.8 m, fixed-supported: screw E*A/(L/2) ~ 240 N/um at mid-travel, nut
           ~ 600 N/um, bearings ~ 750 N/um in series -> k1 = 150 N/um.
       x2: 16 mm screw, 0.55 m: screw ~ 220, nut ~ 450, bearings ~ 600 N/um -> k2 = 120 N/um.
       Two-mass model (rotor side n*(2 pi/p)^2, table side m): reduced masses 20.24 / 10.53 kg,
       first axial mode sqrt(k/mu)/(2 pi) = 433 / 537 Hz; damping c = 2*zeta*sqrt(k*mu) with
       zeta = 0.05: c1 = 5510, c2 = 3555 N s/m.
     The encoder stays on the motor, so the measured error (rotor) and the true table error differ.
  2. Guideway friction with Stribeck and pre-sliding: a passive dcmotor (input="none",
     motorconst 0: no electrical branch) with LuGre on each slide, lugre = "sigma0 sigma1 Fc Fs vs"
     [N/m, N s/m, N, N, m/s]: Coulomb Fc as the rigid model's guideway share (20 / 14 N), static
     Fs = 1.3*Fc, Stribeck velocity 5 mm/s, bristle stiffness sigma0 = Fc/0.5 um (0.5 um of
     pre-sliding at the Coulomb level), bristle damping sigma1 = sqrt(sigma0*m) (damping ratio 0.5
     of the bristle mode). The screw's own friction (nut preload, bearings) stays frictionloss on
     the rotor: L = Fc + frictionloss*2*pi/p = 45.5 / 54.8 N as in Table 1.
  3. Cogging of the motors: a passive dcmotor with cogging = "amplitude poles phase" on each rotor,
     1.2 % of the rated torque (1.27 / 2.39 N m for the 400 / 750 W class motors) at 24 periods per
     revolution (8 poles, 12 slots).
  4. Once-per-revolution torque of the nut (preload variation, screw run-out): a second passive
     cogging element on each rotor with poles = 1, 10 % of the screw's friction torque, as a
     position-periodic torque. MuJoCo has no position-dependent friction; a periodic torque has the
     same period in the tracking error (docs/model.md says where the two differ).
  5. Drive: the motor is a <general> whose first-order filter (filterexact, time constant
     1/(2*pi*1500 Hz) = 106.1 us) is the servo amplifier's current loop: ctrl = commanded current
     [A], act = the current that flows. A period of computation delay: add delay="0.0002"
     nsample="4" to the motors (MuJoCo's actuator delay, in s), or the twin's delay-steps option (one period).

  Numerics: timestep 50 us as in feed_drive_xy.xml (the axial modes at 433 / 537 Hz get 46 / 37
  steps a period), NoSlip for the rotors' frictionloss, and the Euler integrator (joint damping
  implicit, tendon damping explicit: h*c/mu = 0.014, far inside its stability bound).
  Not implicitfast: it takes the LuGre elements' velocity derivative (-sigma1, the pre-sliding
  value) into its implicit step, which adds h*sigma1 = 1.8 / 0.9 kg of apparent mass to the
  carriages even while they slide, and moved the measured axial resonances 2-3.5 % low
  (python -m twin.frf: 424.9 / 518.3 Hz against 433.3 / 537.3 Hz analytic; with Euler within
  0.3 %).
-->
<mujoco model="feed_drive_xy_machine">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.00005" integrator="Euler" noslip_iterations="5">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="135" elevation="-30"/>
    <quality shadowsize="1024" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.22 0.24 0.26" rgb2="0.18 0.2 0.22"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="cast_iron" rgba="0.30 0.32 0.35 1"/>
    <material name="steel" rgba="0.72 0.74 0.77 1" specular="0.8" shininess="0.6"/>
    <material name="screw" rgba="0.80 0.78 0.62 1" specular="0.9" shininess="0.8"/>
    <material name="motor" rgba="0.08 0.08 0.09 1"/>
    <material name="carriage1" rgba="0.20 0.42 0.70 1"/>
    <material name="carriage2" rgba="0.85 0.55 0.15 1"/>
    <material name="marker" rgba="0.9 0.1 0.1 1"/>
  </asset>

  <default>
    <!-- Visual-only geometry: no collisions, no mass (every body has an explicit inertial). -->
    <geom contype="0" conaffinity="0" density="0" group="1"/>
    <default class="slide">
      <joint type="slide" solreffriction="0.0002 1" solimpfriction="0.9999 0.9999 0.001 0.5 2"
             solreflimit="0.0002 1" solimplimit="0.9999 0.9999 0.001 0.5 2"/>
    </default>
    <default class="rotor">
      <joint type="hinge" solreffriction="0.0002 1" solimpfriction="0.9999 0.9999 0.001 0.5 2"/>
    </default>
    <default class="coupling">
      <equality solref="0.0002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -0.8 1.6" dir="-0.4 0.5 -1" diffuse="0.7 0.7 0.7" castshadow="true"/>
    <light name="fill" pos="-0.8 0.6 1.2" dir="0.5 -0.4 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <camera name="overview" pos="0.72 -0.80 0.62" xyaxes="0.74 0.67 0 -0.36 0.40 0.84" fovy="45"/>
    <geom name="floor" type="plane" size="1.5 1.5 0.25" pos="0 0 -0.06" material="floor"/>

    <!-- Machine base and the x guideways. -->
    <geom name="base" type="box" size="0.5 0.32 0.03" pos="0 0 -0.03" material="cast_iron"/>
    <geom name="x_rail_left" type="box" size="0.46 0.012 0.011" pos="0 0.16 0.011" material="steel"/>
    <geom name="x_rail_right" type="box" size="0.46 0.012 0.011" pos="0 -0.16 0.011" material="steel"/>
    <geom name="x_bearing_far" type="box" size="0.02 0.03 0.03" pos="0.44 0 0.03" material="cast_iron"/>
    <geom name="motor1_housing" type="box" size="0.05 0.04 0.04" pos="-0.53 0 0.035" material="motor"/>
    <geom name="motor1_flange" type="box" size="0.012 0.045 0.045" pos="-0.468 0 0.035" material="cast_iron"/>

    <!-- Axis 1 rotor: motor rotor + coupling + screw 1, turning about x. -->
    <body name="rotor1" pos="0 0 0.035">
      <joint name="rotor1" class="rotor" axis="1 0 0" damping="0.0010314496494789984"
             frictionloss="0.04058451048843332"/>
      <inertial pos="0 0 0" mass="2.4" diaginertia="0.00014331881426208677 0.13 0.13"/>
      <geom name="screw1" type="cylinder" fromto="-0.44 0 0 0.44 0 0" size="0.010" material="screw"/>
      <geom name="screw1_flat" type="box" size="0.42 0.0035 0.0012" pos="0 0 0.0095" material="steel"/>
      <geom name="coupling1" type="cylinder" fromto="-0.455 0 0 -0.44 0 0" size="0.018" material="steel"/>
      <geom name="coupling1_mark" type="box" size="0.008 0.004 0.004" pos="-0.448 0 0.018" material="marker"/>
    </body>

    <!-- Carriage 1 (saddle) on the x guideways; it carries the whole y axis. -->
    <body name="carriage1" pos="0 0 0.06">
      <joint name="x1" class="slide" axis="1 0 0" range="-0.2 0.2" damping="60.0"/>
      <inertial pos="0 0 0" mass="15.0" diaginertia="0.33 0.14 0.46"/>
      <geom name="saddle" type="box" size="0.16 0.27 0.02" material="carriage1"/>
      <geom name="x_block_left" type="box" size="0.05 0.02 0.012" pos="0 0.16 -0.03" material="steel"/>
      <geom name="x_block_right" type="box" size="0.05 0.02 0.012" pos="0 -0.16 -0.03" material="steel"/>
      <geom name="x_nut" type="box" size="0.03 0.025 0.012" pos="0 0 -0.03" material="steel"/>
      <geom name="y_rail_left" type="box" size="0.012 0.26 0.011" pos="0.11 0 0.031" material="steel"/>
      <geom name="y_rail_right" type="box" size="0.012 0.26 0.011" pos="-0.11 0 0.031" material="steel"/>
      <geom name="y_bearing_far" type="box" size="0.025 0.015 0.025" pos="0 0.25 0.045" material="carriage1"/>

      <!-- Motor 2 housing, bolted to carriage 1. -->
      <body name="motor2" pos="0 -0.335 0.05">
        <inertial pos="0 0 0" mass="2.9" diaginertia="0.004 0.003 0.004"/>
        <geom name="motor2_housing" type="box" size="0.045 0.055 0.045" material="motor"/>
        <geom name="motor2_flange" type="box" size="0.05 0.01 0.05" pos="0 0.062 0" material="carriage1"/>
      </body>

      <!-- Axis 2 rotor: motor rotor + coupling + screw 2, turning about y. -->
      <body name="rotor2" pos="0 0 0.05">
        <joint name="rotor2" class="rotor" axis="0 1 0" damping="0.0014970204883155405"
               frictionloss="0.0649352167814933"/>
        <inertial pos="0 0 0" mass="1.6" diaginertia="0.041 0.00021758724187192038 0.041"/>
        <geom name="screw2" type="cylinder" fromto="0 -0.26 0 0 0.25 0" size="0.008" material="screw"/>
        <geom name="screw2_flat" type="box" size="0.0028 0.24 0.001" pos="0 0 0.0076" material="steel"/>
        <geom name="coupling2" type="cylinder" fromto="0 -0.272 0 0 -0.26 0" size="0.015" material="steel"/>
        <geom name="coupling2_mark" type="box" size="0.0035 0.006 0.0035" pos="0 -0.266 0.015" material="marker"/>
      </body>

      <!-- Carriage 2 (table) on the y guideways: the workpiece side, with the tool point. -->
      <body name="carriage2" pos="0 0 0.085">
        <joint name="x2" class="slide" axis="0 1 0" range="-0.15 0.15" damping="40.0"/>
        <inertial pos="0 0 0" mass="12.0" diaginertia="0.06 0.06 0.11"/>
        <geom name="table" type="box" size="0.15 0.11 0.018" material="carriage2"/>
        <geom name="y_block_left" type="box" size="0.02 0.04 0.011" pos="0.11 0 -0.027" material="steel"/>
        <geom name="y_block_right" type="box" size="0.02 0.04 0.011" pos="-0.11 0 -0.027" material="steel"/>
        <geom name="fixture" type="box" size="0.05 0.05 0.02" pos="0 0 0.038" material="steel"/>
        <geom name="tool_marker" type="cylinder" size="0.006 0.012" pos="0 0 0.07" material="marker"/>
        <site name="tool" pos="0 0 0.082" size="0.004" rgba="1 0 0 1"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Ball-screw kinematics x - p/(2*pi)*theta (p = 0.01 m) as an axial spring and damper:
         stiffness [N/m], damping [N s/m] (item 1 of the header). -->
    <fixed name="screw1" stiffness="1.5e8" damping="5510">
      <joint joint="x1" coef="1"/>
      <joint joint="rotor1" coef="-0.0015915494309189536"/>
    </fixed>
    <fixed name="screw2" stiffness="1.2e8" damping="3555">
      <joint joint="x2" coef="1"/>
      <joint joint="rotor2" coef="-0.0015915494309189536"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- The motors: ctrl = commanded current [A]; a first-order current loop (item 5). -->
    <general name="motor1" joint="rotor1" gear="0.19856170700144865" ctrlrange="-10 10"
             dyntype="filterexact" dynprm="0.000106103"/>
    <general name="motor2" joint="rotor2" gear="0.31866002705859287" ctrlrange="-10 10"
             dyntype="filterexact" dynprm="0.000106103"/>

    <!-- Guideway friction, LuGre: lugre = "sigma0 [N/m] sigma1 [N s/m] Fc [N] Fs [N] vs [m/s]" (item 2). -->
    <dcmotor name="guideway1" joint="x1" input="none" resistance="1" motorconst="0"
             lugre="4e7 35496 20.0 26.0 0.005"/>
    <dcmotor name="guideway2" joint="x2" input="none" resistance="1" motorconst="0"
             lugre="2.8e7 18330 14.0 18.2 0.005"/>

    <!-- Motor cogging: cogging = "amplitude [N m] periods per revolution phase [rad]" (item 3). -->
    <dcmotor name="cogging1" joint="rotor1" input="none" resistance="1" motorconst="0" cogging="0.0152 24 0"/>
    <dcmotor name="cogging2" joint="rotor2" input="none" resistance="1" motorconst="0" cogging="0.0287 24 0"/>

    <!-- The nut's torque once per revolution = once per lead (item 4): 10 % of the screw friction torque. -->
    <dcmotor name="nut1" joint="rotor1" input="none" resistance="1" motorconst="0" cogging="0.00406 1 0.7"/>
    <dcmotor name="nut2" joint="rotor2" input="none" resistance="1" motorconst="0" cogging="0.00649 1 2.1"/>
  </actuator>

  <custom>
    <numeric name="motor1_back_emf_V_s_per_rad" data="0.2228169203286535"/>
    <numeric name="motor1_impedance_ohm" data="10.0"/>
    <numeric name="motor1_power_factor" data="0.43"/>
    <numeric name="motor2_back_emf_V_s_per_rad" data="0.3183098861837907"/>
    <numeric name="motor2_impedance_ohm" data="15.0"/>
    <numeric name="motor2_power_factor" data="0.45"/>
  </custom>

  <keyframe>
    <key name="home" qpos="0 0 0 0"/>
  </keyframe>
</mujoco>
