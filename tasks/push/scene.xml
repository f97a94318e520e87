<!-- push: push block 1 into its goal zone, then block 2 into its zone. -->
<mujoco model="push">
  <include file="../common/world.xml"/>
  <asset>
    <material name="block_1" rgba="0.85 0.2 0.15 1"/>
    <material name="block_2" rgba="0.15 0.35 0.85 1"/>
    <material name="zone_1" rgba="0.95 0.6 0.5 1"/>
    <material name="zone_2" rgba="0.55 0.75 0.98 1"/>
    <material name="mark" rgba="0.95 0.95 0.9 1"/>
  </asset>
  <worldbody>
    <!-- 4 cm (x, the push direction) x 6 cm x 3 cm blocks, 100 g. priority 1 makes the block's
         own friction (0.5, plastic on wood) hold against the table, so a push low on its back
         face slides it without tipping it (tipping would need a push above 4 cm). The pale
         mark on the +x half of the top makes the push direction visible. -->
    <body name="block_1" pos="0.08 -0.05 0.015">
      <freejoint name="block_1"/>
      <geom name="block_1" class="object" type="box" size="0.02 0.03 0.015" mass="0.1"
            priority="1" friction="0.5 0.005 0.0001" material="block_1"/>
      <geom name="block_1_mark" class="object_visual" type="box" size="0.006 0.018 0.0005"
            pos="0.011 0 0.0151" material="mark"/>
    </body>
    <body name="block_2" pos="-0.08 0.05 0.015">
      <freejoint name="block_2"/>
      <geom name="block_2" class="object" type="box" size="0.02 0.03 0.015" mass="0.1"
            priority="1" friction="0.5 0.005 0.0001" material="block_2"/>
      <geom name="block_2_mark" class="object_visual" type="box" size="0.006 0.018 0.0005"
            pos="0.011 0 0.0151" material="mark"/>
    </body>
    <!-- Goal zones: squares painted on the table, 1.2 cm larger than a block on every side
         (6.4 x 8.4 cm), 1 mm thick. Free bodies so they can be placed, but gravity-compensated
         and without contacts: they neither fall nor touch anything. -->
    <body name="zone_1" pos="0.17 -0.05 0.0005" gravcomp="1">
      <freejoint name="zone_1"/>
      <geom name="zone_1" type="box" size="0.032 0.042 0.0005" mass="0.01" contype="0"
            conaffinity="0" group="1" material="zone_1"/>
    </body>
    <body name="zone_2" pos="0.01 0.05 0.0005" gravcomp="1">
      <freejoint name="zone_2"/>
      <geom name="zone_2" type="box" size="0.032 0.042 0.0005" mass="0.01" contype="0"
            conaffinity="0" group="1" material="zone_2"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.08 -0.05 0.015 1 0 0 0  -0.08 0.05 0.015 1 0 0 0
                           0.17 -0.05 0.0005 1 0 0 0  0.01 0.05 0.0005 1 0 0 0"/>
  </keyframe>
</mujoco>
