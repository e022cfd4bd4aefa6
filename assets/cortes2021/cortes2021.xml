<!--
  Lunar lander with a single double-gimballed, throttled thruster (Cortes-Martinez, Kumar &
  Rodriguez-Cortes 2021, Acta Astronautica 183, Sec. 2, Figs. 1 and 4, Table 1). Body frame: origin at
  the centre of mass, x along the thrust axis at zero gimbal angles (from the footpads to the top).
  See README.md in this folder for every number. The simulator places the lander (freejoint state);
  pos below is only a resting pose for viewers.
-->
<mujoco model="cortes2021">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <default>
    <default class="cortes2021">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1" rgba="0.78 0.74 0.62 1"/>
      </default>
      <default class="collision">
        <geom contype="1" conaffinity="1" group="3" condim="3" friction="0.6 0.005 0.0001"/>
        <default class="hull">
          <geom type="sphere" rgba="0.8 0.2 0.2 0.3"/>
        </default>
        <default class="pad">
          <geom type="sphere" size="0.1" rgba="0.3 0.3 0.3 1"/>
        </default>
      </default>
      <default class="pad_site">
        <!-- touch-sensor volume: a sphere slightly larger than the pad, so it sees the pad's contacts -->
        <site type="sphere" size="0.12" group="4" rgba="0 1 0 0.2"/>
      </default>
      <!-- landing-gear strut: stroke 0.3 m, spring 4.7 kN/m, damper 390 N s/m (README) -->
      <default class="strut">
        <joint type="slide" axis="1 0 0" range="-0.05 0.3" stiffness="4700" damping="390" armature="0"/>
      </default>
      <!-- gimbal hinges and their servos: the command passes the first-order 5 Hz low-pass of Sec. 3.4
           (dyntype filter, time constant 1/(2 pi 5 Hz) = 0.031831 s), then a PD servo
           kp = 400 N m/rad, kv = 4.4 N m s/rad (README) -->
      <default class="gimbal">
        <joint type="hinge" range="-0.2 0.2" damping="0" armature="0.01"/>
        <!-- command range: vehicle.toml main_engine.gimbal_limit_rad -->
        <general dyntype="filter" dynprm="0.031831" gaintype="fixed" gainprm="400" biastype="affine"
                 biasprm="0 -400 -4.4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="lander" pos="0 0 1.55" quat="0.7071068 0 -0.7071068 0" childclass="cortes2021">
      <freejoint name="root"/>
      <!-- 100 kg in all (Table 1): hull 97.75 kg, gimbal 0.05 + 0.2 kg, four feet 0.5 kg each. The hull's
           CoM offset and moments carry the remainder (full precision) so that the whole vehicle's CoM is
           the body origin and its principal moments are J = diag(100, 90, 80) kg m^2 (Table 1). -->
      <inertial pos="0.032225063938618924 0 0" mass="97.75" diaginertia="97.5699 84.22339104859336 74.22339104859336"/>

      <!-- hull: cylinder 1.2 m in diameter from x = -0.7 m to +0.9 m (assumption, README) -->
      <geom name="hull" type="cylinder" size="0.6 0.8" pos="0.1 0 0" zaxis="1 0 0" class="visual"/>
      <!-- hull collision: spheres only (analytic sphere-sphere contact against the planet sphere) -->
      <geom name="hull_core" class="hull" size="0.6" pos="0.1 0 0"/>
      <geom name="hull_lo_0" class="hull" size="0.08" pos="-0.7 0.52 0"/>
      <geom name="hull_lo_1" class="hull" size="0.08" pos="-0.7 0 0.52"/>
      <geom name="hull_lo_2" class="hull" size="0.08" pos="-0.7 -0.52 0"/>
      <geom name="hull_lo_3" class="hull" size="0.08" pos="-0.7 0 -0.52"/>
      <geom name="hull_hi_0" class="hull" size="0.08" pos="0.9 0.52 0"/>
      <geom name="hull_hi_1" class="hull" size="0.08" pos="0.9 0 0.52"/>
      <geom name="hull_hi_2" class="hull" size="0.08" pos="0.9 -0.52 0"/>
      <geom name="hull_hi_3" class="hull" size="0.08" pos="0.9 0 -0.52"/>

      <!-- four legs to footpads; pad centres 1.45 m below the CoM, 1.1 m off the axis at 45 deg between
           y and z; pad radius 0.1 m: with the struts extended the CoM is 1.55 m above flat ground -->
      <geom name="leg_1" class="visual" type="capsule" size="0.03" fromto="-0.7 0.42 0.42 -1.45 0.7778 0.7778"/>
      <geom name="leg_2" class="visual" type="capsule" size="0.03" fromto="-0.7 -0.42 0.42 -1.45 -0.7778 0.7778"/>
      <geom name="leg_3" class="visual" type="capsule" size="0.03" fromto="-0.7 -0.42 -0.42 -1.45 -0.7778 -0.7778"/>
      <geom name="leg_4" class="visual" type="capsule" size="0.03" fromto="-0.7 0.42 -0.42 -1.45 0.7778 -0.7778"/>
      <body name="foot_1" pos="-1.45 0.7778174593052023 0.7778174593052023">
        <joint name="strut_1" class="strut"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>
        <geom name="pad_1" class="pad"/>
        <site name="pad_1" class="pad_site"/>
      </body>
      <body name="foot_2" pos="-1.45 -0.7778174593052023 0.7778174593052023">
        <joint name="strut_2" class="strut"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>
        <geom name="pad_2" class="pad"/>
        <site name="pad_2" class="pad_site"/>
      </body>
      <body name="foot_3" pos="-1.45 -0.7778174593052023 -0.7778174593052023">
        <joint name="strut_3" class="strut"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>
        <geom name="pad_3" class="pad"/>
        <site name="pad_3" class="pad_site"/>
      </body>
      <body name="foot_4" pos="-1.45 0.7778174593052023 -0.7778174593052023">
        <joint name="strut_4" class="strut"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>
        <geom name="pad_4" class="pad"/>
        <site name="pad_4" class="pad_site"/>
      </body>

      <!-- the thruster on a two-axis gimbal, pivot at chi = [-l, 0, 0], l = 1 m (Sec. 2.2, Eq. 14; l from
           B2 of Eq. 29). Outer hinge gimbal_z (about body z, angle beta2), inner hinge gimbal_y (about the
           outer body's y, angle -beta1): thrust direction R_z(beta2) R_y(-beta1) e_x
           = [c_b1 c_b2, c_b1 s_b2, s_b1], Eq. (12). Both gimbal bodies have their CoM at the pivot. -->
      <body name="gimbal_outer" pos="-1 0 0">
        <joint name="gimbal_z" class="gimbal" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="0.0001 0.0001 0.0001"/>
        <body name="engine" pos="0 0 0">
          <joint name="gimbal_y" class="gimbal" axis="0 1 0"/>
          <inertial pos="0 0 0" mass="0.2" diaginertia="0.002 0.002 0.002"/>
          <geom name="nozzle" class="visual" type="cylinder" size="0.08 0.1" pos="-0.1 0 0" zaxis="1 0 0"
                rgba="0.3 0.3 0.3 1"/>
          <geom name="nozzle_exit" class="hull" size="0.08" pos="-0.17 0 0"/>
          <site name="engine" pos="0 0 0" zaxis="1 0 0" size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- the throttled thruster: ctrl = F / F_max, thrust [N] = F_max x filtered ctrl; the simulator
         writes F_max and the 5 Hz low-pass from vehicle.toml [vehicle.main_engine] (README) -->
    <general name="main_engine" site="engine" class="cortes2021" gaintype="fixed" dyntype="filter"
             ctrlrange="0 1" gear="0 0 1 0 0 0"/>
    <general name="gimbal_y" joint="gimbal_y" class="gimbal"/>
    <general name="gimbal_z" joint="gimbal_z" class="gimbal"/>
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
    <key name="home" qpos="0 0 1.55 0.7071068 0 -0.7071068 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
