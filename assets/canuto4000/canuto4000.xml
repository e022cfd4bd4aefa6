<!--
  Mars propulsive-descent lander of Canuto, Molano-Jimenez, Perez-Montenegro, Malan & Martella (2013),
  J. Univ. Sci. Tech. China 43(1), Sec. 1.5.1 (Eq. 35, 40) and Tab. 2. Body frame: origin at the
  centre of mass, x along the thrust (symmetry) axis, from the footpads to the top. The paper's body
  frame (i_b, j_b, k_b) with k_b the thrust axis maps to ours as k_b = x, i_b = y, j_b = z.
  Every number: see README.md in this folder. The lander is placed by the simulator; pos below is
  only a resting pose for viewers.
-->
<mujoco model="canuto4000">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <default>
    <default class="canuto4000">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" rgba="0.78 0.78 0.8 1"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="1" group="3" condim="3" friction="0.6 0.005 0.0001"/>
        <default class="hull">
          <geom type="sphere" rgba="0.8 0.2 0.2 0.3"/>
        </default>
        <default class="pad">
          <geom type="sphere" size="0.15" rgba="0.3 0.3 0.3 1"/>
        </default>
      </default>
      <default class="pad_site">
        <site type="sphere" size="0.17" group="4" rgba="0 1 0 0.2"/>
      </default>
      <default class="engine_site">
        <site type="cylinder" size="0.08 0.1" group="4" rgba="1 0.5 0 1"/>
      </default>
      <!-- braking thruster: throttle 0..1 (ctrl); thrust [N] = gain x filtered throttle; the
           simulator writes the gain (vehicle.toml main_engine.thrust_N, times the thrust noise)
           and the lag (main_engine.time_constant_s) -->
      <default class="engine">
        <general gaintype="fixed" dyntype="filter" ctrlrange="0 1" gear="0 0 1 0 0 0"/>
      </default>
      <!-- landing-gear strut: stroke 0.4 m, spring 150 kN/m, damper 12 kN s/m (assumptions, README) -->
      <default class="strut">
        <joint type="slide" axis="1 0 0" range="-0.05 0.4" stiffness="150000" damping="12000"
               armature="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="lander" pos="0 0 1.45" quat="0.7071068 0 -0.7071068 0" childclass="canuto4000">
      <freejoint name="root"/>
      <!-- 4000 kg in all (Tab. 2: m_0 = 4000 kg): hull 3960 kg, four feet 10 kg each. The hull's CoM
           offset and moments make the whole vehicle's CoM the body origin and its principal moments
           (J_z, J_x, J_x) = (5000, 3000, 3000) kg m^2 about (x, y, z) (Tab. 2), to full precision. -->
      <inertial pos="0.013131313131313131 0 0" mass="3960"
                diaginertia="4768.4 2815.717171717172 2815.717171717172"/>

      <!-- hull: cylinder 1.6 m radius, 1.2 m high, centred on the CoM (assumption, README) -->
      <geom name="hull" type="cylinder" size="1.6 0.6" pos="0 0 0" zaxis="1 0 0" class="visual"/>
      <geom name="hull_core" class="hull" size="0.6" pos="0 0 0"/>
      <geom name="hull_lo_0" class="hull" size="0.1" pos="-0.6 1.5 0"/>
      <geom name="hull_lo_1" class="hull" size="0.1" pos="-0.6 1.0607 1.0607"/>
      <geom name="hull_lo_2" class="hull" size="0.1" pos="-0.6 0 1.5"/>
      <geom name="hull_lo_3" class="hull" size="0.1" pos="-0.6 -1.0607 1.0607"/>
      <geom name="hull_lo_4" class="hull" size="0.1" pos="-0.6 -1.5 0"/>
      <geom name="hull_lo_5" class="hull" size="0.1" pos="-0.6 -1.0607 -1.0607"/>
      <geom name="hull_lo_6" class="hull" size="0.1" pos="-0.6 0 -1.5"/>
      <geom name="hull_lo_7" class="hull" size="0.1" pos="-0.6 1.0607 -1.0607"/>
      <geom name="hull_hi_0" class="hull" size="0.1" pos="0.6 1.5 0"/>
      <geom name="hull_hi_1" class="hull" size="0.1" pos="0.6 0 1.5"/>
      <geom name="hull_hi_2" class="hull" size="0.1" pos="0.6 -1.5 0"/>
      <geom name="hull_hi_3" class="hull" size="0.1" pos="0.6 0 -1.5"/>

      <!-- four braking thrusters on outriggers, application points [+-r, +-r, -h] of Sec. 1.5.1 with
           r = 2 m, h = 0.25 m, canted outward on a cone of semi-aperture beta = 0.35 rad: site z axis
           = force on the vehicle (cos beta along x, sin beta toward the axis side they sit opposite).
           engine_k is the paper's thruster k of Eq. (35): 1 -> +M_y, 2 -> -M_x, 3 -> -M_y, 4 -> +M_x
           (paper's M_x, M_y = torques about our y, z). -->
      <geom name="arm_y" class="visual" type="capsule" size="0.05" fromto="-0.25 -2 0 -0.25 2 0"/>
      <geom name="arm_z" class="visual" type="capsule" size="0.05" fromto="-0.25 0 -2 -0.25 0 2"/>
      <site name="engine_1" class="engine_site" pos="-0.25 -2 0" zaxis="0.9393727128473789 0.34289780745545134 0"/>
      <site name="engine_2" class="engine_site" pos="-0.25 0 -2" zaxis="0.9393727128473789 0 0.34289780745545134"/>
      <site name="engine_3" class="engine_site" pos="-0.25 2 0" zaxis="0.9393727128473789 -0.34289780745545134 0"/>
      <site name="engine_4" class="engine_site" pos="-0.25 0 2" zaxis="0.9393727128473789 0 -0.34289780745545134"/>
      <!-- despin assembly: a pure torque about body x (assumption V of the paper) -->
      <site name="despin" pos="0 0 0" size="0.05" group="4"/>

      <!-- four legs between the thruster arms; pad centres 1.3 m below the CoM, 2.4 m off the axis,
           pad radius 0.15 m: struts extended, the CoM is 1.45 m above flat ground -->
      <geom name="leg_1" class="visual" type="capsule" size="0.05" fromto="-0.6 1.0607 1.0607 -1.3 1.7 1.7"/>
      <geom name="leg_2" class="visual" type="capsule" size="0.05" fromto="-0.6 -1.0607 1.0607 -1.3 -1.7 1.7"/>
      <geom name="leg_3" class="visual" type="capsule" size="0.05" fromto="-0.6 -1.0607 -1.0607 -1.3 -1.7 -1.7"/>
      <geom name="leg_4" class="visual" type="capsule" size="0.05" fromto="-0.6 1.0607 -1.0607 -1.3 1.7 -1.7"/>
      <body name="foot_1" pos="-1.3 1.7 1.7">
        <joint name="strut_1" class="strut"/>
        <inertial pos="0 0 0" mass="10" diaginertia="0.1 0.1 0.1"/>
        <geom name="pad_1" class="pad"/>
        <site name="pad_1" class="pad_site"/>
      </body>
      <body name="foot_2" pos="-1.3 -1.7 1.7">
        <joint name="strut_2" class="strut"/>
        <inertial pos="0 0 0" mass="10" diaginertia="0.1 0.1 0.1"/>
        <geom name="pad_2" class="pad"/>
        <site name="pad_2" class="pad_site"/>
      </body>
      <body name="foot_3" pos="-1.3 -1.7 -1.7">
        <joint name="strut_3" class="strut"/>
        <inertial pos="0 0 0" mass="10" diaginertia="0.1 0.1 0.1"/>
        <geom name="pad_3" class="pad"/>
        <site name="pad_3" class="pad_site"/>
      </body>
      <body name="foot_4" pos="-1.3 1.7 -1.7">
        <joint name="strut_4" class="strut"/>
        <inertial pos="0 0 0" mass="10" diaginertia="0.1 0.1 0.1"/>
        <geom name="pad_4" class="pad"/>
        <site name="pad_4" class="pad_site"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="engine_1" site="engine_1" class="engine"/>
    <general name="engine_2" site="engine_2" class="engine"/>
    <general name="engine_3" site="engine_3" class="engine"/>
    <general name="engine_4" site="engine_4" class="engine"/>
    <!-- despin torque [N m] about body x = gain x filtered command (-1..1); the simulator writes
         gain and lag from vehicle.toml [vehicle.despin] -->
    <general name="despin" site="despin" class="canuto4000" gaintype="fixed" dyntype="filter"
             ctrlrange="-1 1" gear="0 0 0 1 0 0"/>
    <!-- propellant consumed [kg]: integrator driven by the engines' mass flow; no force -->
    <general name="propellant" site="despin" gear="0 0 0 0 0 0" dyntype="integrator"
             gaintype="fixed" gainprm="0" ctrllimited="false"/>
  </actuator>

  <sensor>
    <touch name="pad_1_touch" site="pad_1"/>
    <touch name="pad_2_touch" site="pad_2"/>
    <touch name="pad_3_touch" site="pad_3"/>
    <touch name="pad_4_touch" site="pad_4"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 1.45 0.7071068 0 -0.7071068 0 0 0 0 0"/>
  </keyframe>
</mujoco>
