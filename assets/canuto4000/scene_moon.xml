<!-- The Canuto (2013) Mars lander over the Moon: the same vehicle file in another world (structure check). -->
<mujoco model="canuto4000_moon">
  <include file="../planets/moon.xml"/>
  <include file="canuto4000.xml"/>
</mujoco>
