<!-- The Cortes-Martinez (2021) lander over the Moon (Menagerie style: the scene includes the vehicle). -->
<mujoco model="cortes2021_moon">
  <include file="../planets/moon.xml"/>
  <include file="cortes2021.xml"/>
</mujoco>
