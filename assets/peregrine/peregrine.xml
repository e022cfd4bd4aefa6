<!--
  Peregrine-class lunar lander (Pontani, Celani & Carletta 2023, Section 2, Fig. 1, Table 2).
  Body frame: origin at the centre of mass, x (iota) along the longitudinal axis, pointing from the
  footpads to the top; the main engine thrusts along +x. See README.md in this folder for every number.
  The lander is placed by the simulator (freejoint state); pos below is only a resting pose for viewers.
-->
<mujoco model="peregrine">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <default>
    <default class="peregrine">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" rgba="0.75 0.75 0.78 1"/>
      </default>
      <!-- collision geoms meet the ground (contype and conaffinity 1) but never each other
           (conaffinity 0): far from the ground the simulator then skips collision detection -->
      <default class="collision">
        <geom contype="1" conaffinity="0" group="3" condim="3" friction="0.6 0.005 0.0001"/>
        <default class="hull">
          <geom type="sphere" rgba="0.8 0.2 0.2 0.3"/>
        </default>
        <default class="pad">
          <geom type="sphere" size="0.15" rgba="0.3 0.3 0.3 1"/>
        </default>
      </default>
      <default class="jet_site">
        <site type="cylinder" size="0.03 0.05" group="4" rgba="1 0.5 0 1"/>
      </default>
      <default class="pad_site">
        <!-- touch-sensor volume: a sphere slightly larger than the pad, so it sees the pad's contacts -->
        <site type="sphere" size="0.17" group="4" rgba="0 1 0 0.2"/>
      </default>
      <!-- side jets: on/off valve (ctrl 0/1) with a first-order lag; gain = thrust [N]. The
           simulator writes both from vehicle.toml [vehicle.jets] (the valve time constant, and the
           thrust following the blowdown and the noise of Eq. (60) at every integrator stage) -->
      <default class="jet">
        <general gaintype="fixed" dyntype="filter" ctrlrange="0 1" gear="0 0 1 0 0 0"/>
      </default>
      <!-- landing-gear strut: stroke 0.3 m, spring 60 kN/m, damper 5 kN s/m (assumptions, README) -->
      <default class="strut">
        <joint type="slide" axis="1 0 0" range="-0.05 0.3" stiffness="60000" damping="5000"
               armature="0"/>
      </default>
      <default class="gimbal">
        <joint type="hinge" range="-0.2 0.2" damping="0" armature="0.01"/>
        <!-- servo; its command range is vehicle.toml main_engine.gimbal_limit_rad -->
        <position kp="400" kv="20"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="lander" pos="0 0 0.95" quat="0.7071068 0 -0.7071068 0" childclass="peregrine">
      <freejoint name="root"/>
      <!-- 1283 kg in all (Sec. 2: m0 = 1283 kg): hull 1261 kg, gimballed engine 2 kg, four
           footpads 5 kg each. The hull's CoM offset and moments are chosen (to full precision)
           so that the whole vehicle's CoM is the body origin and its principal moments are
           (1600, 819, 819) kg m^2; see README.md (the paper's set violates the triangle inequality). -->
      <inertial pos="0.01360031720856463 0 0" mass="1261" diaginertia="1554.7866204 782.5800647598732 782.5800647598732"/>

      <!-- cylinder 2 m diameter x 2 m high (Sec. 2); its bottom 0.55 m below the CoM -->
      <geom name="hull" type="cylinder" size="1 1" pos="0.45 0 0" zaxis="1 0 0" class="visual"
            rgba="0.8 0.8 0.82 1"/>
      <!-- hull collision: spheres only (analytic sphere-sphere contact against the planet sphere;
           general convex-convex detection is not reliable against a 1738-km sphere) -->
      <geom name="hull_core" class="hull" size="1" pos="0.45 0 0"/>
      <geom name="hull_lo_0" class="hull" size="0.1" pos="-0.45 0.9000 0.0000"/>
      <geom name="hull_lo_1" class="hull" size="0.1" pos="-0.45 0.6364 0.6364"/>
      <geom name="hull_lo_2" class="hull" size="0.1" pos="-0.45 0.0000 0.9000"/>
      <geom name="hull_lo_3" class="hull" size="0.1" pos="-0.45 -0.6364 0.6364"/>
      <geom name="hull_lo_4" class="hull" size="0.1" pos="-0.45 -0.9000 0.0000"/>
      <geom name="hull_lo_5" class="hull" size="0.1" pos="-0.45 -0.6364 -0.6364"/>
      <geom name="hull_lo_6" class="hull" size="0.1" pos="-0.45 -0.0000 -0.9000"/>
      <geom name="hull_lo_7" class="hull" size="0.1" pos="-0.45 0.6364 -0.6364"/>
      <geom name="hull_hi_0" class="hull" size="0.1" pos="1.35 0.9000 0.0000"/>
      <geom name="hull_hi_1" class="hull" size="0.1" pos="1.35 0.6364 0.6364"/>
      <geom name="hull_hi_2" class="hull" size="0.1" pos="1.35 0.0000 0.9000"/>
      <geom name="hull_hi_3" class="hull" size="0.1" pos="1.35 -0.6364 0.6364"/>
      <geom name="hull_hi_4" class="hull" size="0.1" pos="1.35 -0.9000 0.0000"/>
      <geom name="hull_hi_5" class="hull" size="0.1" pos="1.35 -0.6364 -0.6364"/>
      <geom name="hull_hi_6" class="hull" size="0.1" pos="1.35 -0.0000 -0.9000"/>
      <geom name="hull_hi_7" class="hull" size="0.1" pos="1.35 0.6364 -0.6364"/>

      <!-- four legs to footpads; pad centres 0.80 m below the CoM, pad radius 0.15 m: with the
           struts extended the CoM is 0.95 m above flat ground (Sec. 6, final CoM altitude 0.95 m).
           Each foot slides on a strut along body x (compression > 0), spring-damper, see README. -->
      <geom name="leg_1" class="visual" type="capsule" size="0.04" fromto="-0.45 0.60 0.60 -0.80 1.0607 1.0607"/>
      <geom name="leg_2" class="visual" type="capsule" size="0.04" fromto="-0.45 -0.60 0.60 -0.80 -1.0607 1.0607"/>
      <geom name="leg_3" class="visual" type="capsule" size="0.04" fromto="-0.45 -0.60 -0.60 -0.80 -1.0607 -1.0607"/>
      <geom name="leg_4" class="visual" type="capsule" size="0.04" fromto="-0.45 0.60 -0.60 -0.80 1.0607 -1.0607"/>
      <body name="foot_1" pos="-0.8 1.0607 1.0607">
        <joint name="strut_1" class="strut"/>
        <inertial pos="0 0 0" mass="5" diaginertia="0.045 0.045 0.045"/>
        <geom name="pad_1" class="pad"/>
        <site name="pad_1" class="pad_site"/>
      </body>
      <body name="foot_2" pos="-0.8 -1.0607 1.0607">
        <joint name="strut_2" class="strut"/>
        <inertial pos="0 0 0" mass="5" diaginertia="0.045 0.045 0.045"/>
        <geom name="pad_2" class="pad"/>
        <site name="pad_2" class="pad_site"/>
      </body>
      <body name="foot_3" pos="-0.8 -1.0607 -1.0607">
        <joint name="strut_3" class="strut"/>
        <inertial pos="0 0 0" mass="5" diaginertia="0.045 0.045 0.045"/>
        <geom name="pad_3" class="pad"/>
        <site name="pad_3" class="pad_site"/>
      </body>
      <body name="foot_4" pos="-0.8 1.0607 -1.0607">
        <joint name="strut_4" class="strut"/>
        <inertial pos="0 0 0" mass="5" diaginertia="0.045 0.045 0.045"/>
        <geom name="pad_4" class="pad"/>
        <site name="pad_4" class="pad_site"/>
      </body>

      <!-- 12 side jets on the hull rim at the CoM station, torque arm b_i = 1 m (Table 2).
           Site z axis = direction of the force on the vehicle.
           Set 1 (torque about x): plane x = 0, tangential on the rim, alternating in sense:
           01 at +y firing +z, 03 at +z firing +y, 02 at -y firing -z, 04 at -z firing -y.
           Besides the roll couples, the adjacent pairs 01+03, 01+04, 02+03, 02+04 are pure forces
           along the four diagonals of the y-z plane (horizontal-velocity correction, Sec. 4).
           Set 2 (torque about y): plane y = 0, jets at z = +-1 m firing along +-x.
           Set 3 (torque about z): plane z = 0, jets at y = +-1 m firing along +-x.
           Couples: 01+02 -> +x, 03+04 -> -x, 05+06 -> +y, 07+08 -> -y, 09+10 -> +z, 11+12 -> -z. -->
      <site name="jet_01" class="jet_site" pos="0 1 0" zaxis="0 0 1"/>
      <site name="jet_02" class="jet_site" pos="0 -1 0" zaxis="0 0 -1"/>
      <site name="jet_03" class="jet_site" pos="0 0 1" zaxis="0 1 0"/>
      <site name="jet_04" class="jet_site" pos="0 0 -1" zaxis="0 -1 0"/>
      <site name="jet_05" class="jet_site" pos="0 0 1" zaxis="1 0 0"/>
      <site name="jet_06" class="jet_site" pos="0 0 -1" zaxis="-1 0 0"/>
      <site name="jet_07" class="jet_site" pos="0 0 -1" zaxis="1 0 0"/>
      <site name="jet_08" class="jet_site" pos="0 0 1" zaxis="-1 0 0"/>
      <site name="jet_09" class="jet_site" pos="0 -1 0" zaxis="1 0 0"/>
      <site name="jet_10" class="jet_site" pos="0 1 0" zaxis="-1 0 0"/>
      <site name="jet_11" class="jet_site" pos="0 1 0" zaxis="1 0 0"/>
      <site name="jet_12" class="jet_site" pos="0 -1 0" zaxis="-1 0 0"/>

      <!-- main engine on a two-axis gimbal at the hull bottom; thrust line through the CoM at zero angles -->
      <body name="gimbal_outer" pos="-0.50 0 0">
        <joint name="gimbal_y" class="gimbal" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"/>
        <body name="engine" pos="0 0 0">
          <joint name="gimbal_z" class="gimbal" axis="0 0 1"/>
          <inertial pos="-0.10 0 0" mass="1.5" diaginertia="0.02 0.03 0.03"/>
          <geom name="nozzle" class="visual" type="cylinder" size="0.12 0.125" pos="-0.125 0 0" zaxis="1 0 0"
                rgba="0.3 0.3 0.3 1"/>
          <site name="engine" pos="0 0 0" zaxis="1 0 0" size="0.05"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- main engine: throttle 0..1 (ctrl), thrust [N] = gain x filtered throttle; the simulator
         writes the gain and the lag from vehicle.toml [vehicle.main_engine] -->
    <general name="main_engine" site="engine" class="peregrine" gaintype="fixed" dyntype="filter"
             ctrlrange="0 1" gear="0 0 1 0 0 0"/>
    <position name="gimbal_y" joint="gimbal_y" class="gimbal"/>
    <position name="gimbal_z" joint="gimbal_z" class="gimbal"/>
    <general name="jet_01" site="jet_01" class="jet"/>
    <general name="jet_02" site="jet_02" class="jet"/>
    <general name="jet_03" site="jet_03" class="jet"/>
    <general name="jet_04" site="jet_04" class="jet"/>
    <general name="jet_05" site="jet_05" class="jet"/>
    <general name="jet_06" site="jet_06" class="jet"/>
    <general name="jet_07" site="jet_07" class="jet"/>
    <general name="jet_08" site="jet_08" class="jet"/>
    <general name="jet_09" site="jet_09" class="jet"/>
    <general name="jet_10" site="jet_10" class="jet"/>
    <general name="jet_11" site="jet_11" class="jet"/>
    <general name="jet_12" site="jet_12" class="jet"/>
    <!-- propellant consumed [kg]: an integrator whose input (ctrl) the simulator sets to the mass
         flow [kg/s] at every integrator stage; no force (gear 0) -->
    <general name="propellant" site="engine" gear="0 0 0 0 0 0" dyntype="integrator" gaintype="fixed"
             gainprm="0" ctrllimited="false"/>
  </actuator>

  <sensor>
    <touch name="pad_1_touch" site="pad_1"/>
    <touch name="pad_2_touch" site="pad_2"/>
    <touch name="pad_3_touch" site="pad_3"/>
    <touch name="pad_4_touch" site="pad_4"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.95 0.7071068 0 -0.7071068 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
