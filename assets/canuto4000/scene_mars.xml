<!-- The Canuto (2013) Mars lander over Mars (planet-fixed world, ../planets/mars.xml). -->
<mujoco model="canuto4000_mars">
  <include file="../planets/mars.xml"/>
  <include file="canuto4000.xml"/>
</mujoco>
