<!-- The Peregrine lander over the Moon (Menagerie style: the scene includes the vehicle). -->
<mujoco model="peregrine_moon">
  <include file="../planets/moon.xml"/>
  <include file="peregrine.xml"/>
</mujoco>
