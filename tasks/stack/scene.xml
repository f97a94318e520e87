<!-- stack: cubes A then B stacked on the goal pad, in order. -->
<mujoco model="stack">
  <include file="../common/world.xml"/>
  <asset>
    <material name="cube_a" rgba="0.85 0.2 0.15 1"/>
    <material name="cube_b" rgba="0.2 0.65 0.25 1"/>
    <material name="pad" rgba="0.2 0.3 0.8 1"/>
    <material name="mark" rgba="0.95 0.95 0.9 1"/>
  </asset>
  <worldbody>
    <!-- 4 cm, 40 g cubes; the pale mark on +x makes the yaw unambiguous (a bare cube repeats
         every 90 degrees, inside the 120 degree placement range). -->
    <body name="cube_a" pos="0.1 0 0.02">
      <freejoint name="cube_a"/>
      <geom name="cube_a" class="object" type="box" size="0.02 0.02 0.02" mass="0.04"
            material="cube_a"/>
      <geom name="cube_a_mark" class="object_visual" type="box" size="0.006 0.012 0.0005"
            pos="0.011 0 0.0201" material="mark"/>
    </body>
    <body name="cube_b" pos="-0.1 0 0.02">
      <freejoint name="cube_b"/>
      <geom name="cube_b" class="object" type="box" size="0.02 0.02 0.02" mass="0.04"
            material="cube_b"/>
      <geom name="cube_b_mark" class="object_visual" type="box" size="0.006 0.012 0.0005"
            pos="0.011 0 0.0201" material="mark"/>
    </body>
    <!-- 9 cm square goal pad, 5 mm thick, with a mark on +x. -->
    <body name="pad" pos="0 0.1 0.0025">
      <freejoint name="pad"/>
      <geom name="pad" class="object" type="box" size="0.045 0.045 0.0025" mass="0.3"
            material="pad"/>
      <geom name="pad_mark" class="object_visual" type="box" size="0.008 0.025 0.0005"
            pos="0.033 0 0.0026" material="mark"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.1 0 0.02 1 0 0 0  -0.1 0 0.02 1 0 0 0  0 0.1 0.0025 1 0 0 0"/>
  </keyframe>
</mujoco>
