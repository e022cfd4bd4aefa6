<!-- The Peregrine lander over Mars: the same vehicle file in another world (structure check). -->
<mujoco model="peregrine_mars">
  <include file="../planets/mars.xml"/>
  <include file="peregrine.xml"/>
</mujoco>
