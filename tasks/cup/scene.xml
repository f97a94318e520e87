<!-- cup: pick the cup up and place it upright on the plate. -->
<mujoco model="cup">
  <include file="../common/world.xml"/>
  <asset>
    <material name="cup" rgba="0.8 0.15 0.12 1"/>
    <material name="plate" rgba="0.92 0.92 0.88 1"/>
    <material name="plate_rim" rgba="0.15 0.3 0.75 1"/>
  </asset>
  <worldbody>
    <!-- 5 cm wide, 8 cm tall, 100 g; the handle on +x makes its yaw visible. -->
    <body name="cup" pos="0.05 0 0.04">
      <freejoint name="cup"/>
      <geom name="cup" class="object" type="cylinder" size="0.025 0.04" mass="0.1"
            material="cup"/>
      <geom name="cup_handle" class="object" type="box" size="0.008 0.004 0.018"
            pos="0.032 0 0.005" mass="0.005" material="cup"/>
    </body>
    <!-- 16 cm plate with a blue mark on +x so its yaw is visible too. -->
    <body name="plate" pos="-0.08 0 0.006">
      <freejoint name="plate"/>
      <geom name="plate" class="object" type="cylinder" size="0.08 0.006" mass="0.4"
            material="plate"/>
      <geom name="plate_mark" class="object_visual" type="box" size="0.012 0.03 0.0005"
            pos="0.06 0 0.0062" material="plate_rim"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.05 0 0.04 1 0 0 0  -0.08 0 0.006 1 0 0 0"/>
  </keyframe>
</mujoco>
