<!--
  Mars in the planet-fixed (rotating) frame: MuJoCo's world frame is the planet-fixed frame pcpf
  (origin at the centre of mass, z along the spin axis). The ground is therefore static, contacts and
  friction act relative to the surface, and the simulator injects the Coriolis, centrifugal and
  rotating-frame attitude terms so that the dynamics equal the inertial-frame equations
  (mjlander/callbacks.py). Gravity is injected too (spherical harmonics): MuJoCo's is off.
  The surface is a sphere at the gravity field's reference radius (3396 km, JGMRO_120D header (mars_constants.txt)):
  a sphere, not a tangent plane, so the ground never cuts an orbit.
-->
<mujoco model="mars">
  <option gravity="0 0 0" timestep="0.001" integrator="Euler"/>
  <visual>
    <map znear="0.001" zfar="10000"/>
  </visual>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 1" dir="0 0 -1"/>
    <geom name="surface" type="sphere" size="3396000" rgba="0.7 0.4 0.25 1"
          contype="1" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"/>
  </worldbody>
</mujoco>
