<!--
  Two-axis ball-screw X-Y table: the plant of
  "Adaptive Sliding Mode Control With Feedforward Compensator for Energy-Efficient and
  High-Speed Precision Motion of Feed Drive Systems" (eq. 3, Table 1).

  Public contract (the twin refuses a model without it; see docs/model.md):
    slide joints   x1, x2          carriage positions [m]
    hinge joints   rotor1, rotor2  motor rotor + coupling + screw angles [rad]
    fixed tendons  screw1, screw2  x - p/(2*pi)*theta, held at 0 by tendon equalities of the same names
    actuators      motor1, motor2  ctrl = armature current [A], gear = torque constant kt [N m/A]

  Derivation of the parameter split (all SI). Lead p = 10 mm on both axes (the encoder
  resolution 76.29 nm of the paper is 10 mm / 2^17), so R = (2*pi/p)^2 = 394784.176 1/m^2.
  Eq. (3): Je = n*R + m,  Be = h*R + c,  L = f_slide + tau_rotor*(2*pi/p),  Kmu = kt*(2*pi/p).

  Axis 2 (upper, y): moving mass m2 = carriage 2 (saddle, nut, fixture) = 12.0 kg
    n2 = (97.90 - 12.0)/R = 2.1758724187e-4 kg m^2
       = screw 2 (steel, d 16 mm, 0.55 m: 2.78e-5) + coupling and 750 W-class rotor (1.90e-4)
    c2 = 40.0 N s/m (guideway blocks and seals),  h2 = (631.0 - 40.0)/R = 1.4970204883e-3 N m s/rad
    L2 = 14.0 N on the guideways + 0.0649352168 N m on the screw (nut preload, bearings) = 54.8 N
    kt2 = 200.22*p/(2*pi) = 0.31866002706 N m/A
  Axis 1 (lower, x): moving mass m1 = everything on the x slide
       = carriage 1 (15.0) + motor 2 housing (2.9) + rotor 2 with screw 2 (1.6) + carriage 2 (12.0) = 31.5 kg
    n1 = (88.08 - 31.5)/R = 1.4331881426e-4 kg m^2
       = screw 1 (steel, d 20 mm, 0.80 m: 9.86e-5) + coupling and 400 W-class rotor (4.47e-5)
    c1 = 60.0 N s/m,  h1 = (467.2 - 60.0)/R = 1.0314496495e-3 N m s/rad
    L1 = 20.0 N on the guideways + 0.0405845105 N m on the screw = 45.5 N
    kt1 = 124.76*p/(2*pi) = 0.19856170700 N m/A
  Why Je1 < Je2 although axis 1 carries axis 2: with a 10 mm lead the rotor inertia is
  reflected by R ~ 3.9e5, so the larger motor of axis 2 (Kmu2 > Kmu1 in Table 1) outweighs the
  19.5 kg that axis 1 carries: 1.433e-4*R + 31.5 = 88.08 < 2.176e-4*R + 12.0 = 97.90.

  Motor electrical data (custom numerics, for the energy model of eqs. 27-31): the back-EMF
  constant ke [V s/rad] with KE = ke*2*pi/p [V s/m] of Table 1, the impedance Z [ohm] and the
  power factor Pf: ke1 = 140*p/(2*pi) = 0.2228169203, ke2 = 200*p/(2*pi) = 0.3183098862.

  Drive current limit (ctrlrange): +-10 A on both axes, the peak current of a 400 W / 750 W
  class servo amplifier (about three times rated): peak force Kmu*10 A = 1248 N and 2002 N.

  Numerics: timestep 50 us = a quarter of the 0.2 ms control period (the controller holds its
  command for four physics steps). At 100 us the time-stepping error of the stick-slip phases
  alone moved ASMCU's mean error on x2 by 28 % from the exact solution of eq. (3); at 50 us it
  is within 9 % (docs/model.md, "Exact stick"). implicitfast integrates the joint damping
  implicitly at no extra cost. The screw equality uses solref 0.2 ms and solimp 0.9999, which
  keeps |x - p/(2*pi)*theta| below 1 nm at 200 mm/s; the default solref (20 ms) would let the
  coupling slip by hundreds of um.
  Exact Coulomb stick: MuJoCo's frictionloss is a soft constraint that creeps at rest (nm/s),
  which eq. (12)'s L*sign(xd) turns into +-L kicks. noslip_iterations="5" (MuJoCo's NoSlip
  post-solver) makes the friction rows hard: a held axis stays put to 0.0 nm. The twin lumps
  each rigid axis's frictionloss on its rotor joint when it loads the model (the same L; two
  friction rows on one rigid body would be statically indeterminate) and reads velocities
  below 1 pm/s, NoSlip's round-off, as 0. solreffriction and solimpfriction stiffen the main
  solve's friction as well.
  solreflimit and solimplimit make the joint ranges hard end stops: at the drive's peak force a
  carriage stops 0.1 mm beyond its range (the default soft limit let it go 13-18 mm further).
  Gravity is along -z, normal to both slides, so it does no work on the axes.

  To study a plant change, edit a mass, damping, frictionloss or gear here and rerun
  the twin with its describe option (python -m twin.run, option describe): it derives Je, Be, L
  and Kmu from the compiled model.
-->
<mujoco model="feed_drive_xy">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.00005" integrator="implicitfast" noslip_iterations="5">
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
      <joint name="x1" class="slide" axis="1 0 0" range="-0.2 0.2" damping="60.0" frictionloss="20.0"/>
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
        <joint name="x2" class="slide" axis="0 1 0" range="-0.15 0.15" damping="40.0" frictionloss="14.0"/>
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
    <!-- Ball-screw kinematics: x - p/(2*pi)*theta with p = 0.01 m. -->
    <fixed name="screw1">
      <joint joint="x1" coef="1"/>
      <joint joint="rotor1" coef="-0.0015915494309189536"/>
    </fixed>
    <fixed name="screw2">
      <joint joint="x2" coef="1"/>
      <joint joint="rotor2" coef="-0.0015915494309189536"/>
    </fixed>
  </tendon>

  <equality>
    <tendon name="screw1" class="coupling" tendon1="screw1"/>
    <tendon name="screw2" class="coupling" tendon1="screw2"/>
  </equality>

  <actuator>
    <motor name="motor1" joint="rotor1" gear="0.19856170700144865" ctrlrange="-10 10"/>
    <motor name="motor2" joint="rotor2" gear="0.31866002705859287" ctrlrange="-10 10"/>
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
