<!-- insert: pick the keyed peg up and insert it into the matching hole of the block. -->
<mujoco model="insert">
  <include file="../common/world.xml"/>
  <asset>
    <material name="peg" rgba="0.95 0.65 0.1 1"/>
    <material name="peg_top" rgba="0.55 0.3 0.05 1"/>
    <material name="block" rgba="0.25 0.45 0.75 1"/>
    <material name="hole_floor" rgba="0.08 0.1 0.18 1"/>
  </asset>
  <worldbody>
    <!-- A standing wooden peg, 8 cm tall, 70 g: a 4 x 2.8 cm bar with a key tab (8 mm out,
         1 cm wide, full height) on its +x end, so it fits its hole one way only. The jaw holds
         it across its 2.8 cm width. Body frame: origin at the bar's centre, half-way up; +x
         through the key. -->
    <body name="peg" pos="0.08 0 0.04">
      <freejoint name="peg"/>
      <geom name="peg" class="object" type="box" size="0.02 0.014 0.04" mass="0.065"
            material="peg"/>
      <geom name="peg_key" class="object" type="box" size="0.004 0.005 0.04"
            pos="0.024 0 0" mass="0.005" material="peg"/>
      <geom name="peg_top_mark" class="object_visual" type="box" size="0.008 0.004 0.0005"
            pos="0.012 0 0.0401" material="peg_top"/>
    </body>
    <!-- A 9 x 7.5 cm block, 3 cm tall, 500 g, with a 2.6 cm deep hole of the peg's shape and
         3.5 mm of clearance on every side (a 4.7 x 3.5 cm slot with a 0.8 x 1.7 cm notch for
         the key). Body frame: origin at the block's centre (1.5 cm above its base), the hole's
         axis through it; +x through the notch. -->
    <body name="block" pos="-0.08 0 0.015">
      <freejoint name="block"/>
      <geom name="block_base" class="object" type="box" size="0.045 0.0375 0.002"
            pos="0 0 -0.013" mass="0.12" material="hole_floor"/>
      <!-- walls, from z = -0.011 (the hole's floor) to the top at z = 0.015 -->
      <geom name="block_wall_w" class="object" type="box" size="0.01075 0.0375 0.013"
            pos="-0.03425 0 0.002" mass="0.1" material="block"/>
      <geom name="block_wall_s" class="object" type="box" size="0.03425 0.01 0.013"
            pos="0.01075 -0.0275 0.002" mass="0.11" material="block"/>
      <geom name="block_wall_n" class="object" type="box" size="0.03425 0.01 0.013"
            pos="0.01075 0.0275 0.002" mass="0.11" material="block"/>
      <geom name="block_wall_e" class="object" type="box" size="0.00675 0.0175 0.013"
            pos="0.03825 0 0.002" mass="0.04" material="block"/>
      <geom name="block_notch_n" class="object" type="box" size="0.004 0.0045 0.013"
            pos="0.0275 0.013 0.002" mass="0.01" material="block"/>
      <geom name="block_notch_s" class="object" type="box" size="0.004 0.0045 0.013"
            pos="0.0275 -0.013 0.002" mass="0.01" material="block"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.08 0 0.04 1 0 0 0  -0.08 0 0.015 1 0 0 0"/>
  </keyframe>
</mujoco>
