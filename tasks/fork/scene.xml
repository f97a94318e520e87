<!-- fork: pick the toy fork up by its handle and lay it into its holder, between the clamps. -->
<mujoco model="fork">
  <include file="../common/world.xml"/>
  <asset>
    <material name="fork_handle" rgba="0.85 0.25 0.15 1"/>
    <material name="fork_head" rgba="0.78 0.8 0.84 1"/>
    <material name="tine_gap" rgba="0.35 0.35 0.38 1"/>
    <material name="holder" rgba="0.15 0.45 0.3 1"/>
    <material name="holder_wall" rgba="0.9 0.85 0.3 1"/>
  </asset>
  <worldbody>
    <!-- A 15 cm toy fork, 35 g, lying flat. Body frame: origin on the handle, 1.5 cm from its
         front end, at half the handle's height (the grasp point, 2 mm from the centre of mass);
         +x points to the tines. Handle: 9 cm long, 2.2 cm wide, 1.6 cm tall (a chunky
         children's grip, wide enough for the jaw to squeeze); head: 6 cm long, 2.9 cm wide,
         8 mm thick, flush with the handle's bottom; three dark slits mark the tines. -->
    <body name="fork" pos="0.08 0 0.008">
      <freejoint name="fork"/>
      <geom name="fork_handle" class="object" type="box" size="0.045 0.011 0.008"
            pos="-0.03 0 0" mass="0.02" material="fork_handle"/>
      <geom name="fork_head" class="object" type="box" size="0.03 0.0145 0.004"
            pos="0.045 0 -0.004" mass="0.015" material="fork_head"/>
      <geom name="fork_tine_gap_l" class="object_visual" type="box" size="0.016 0.0015 0.0003"
            pos="0.059 0.0055 0.0001" material="tine_gap"/>
      <geom name="fork_tine_gap_c" class="object_visual" type="box" size="0.016 0.0015 0.0003"
            pos="0.059 0 0.0001" material="tine_gap"/>
      <geom name="fork_tine_gap_r" class="object_visual" type="box" size="0.016 0.0015 0.0003"
            pos="0.059 -0.0055 0.0001" material="tine_gap"/>
    </body>
    <!-- The holder: an 18 x 6 cm, 6 mm thick tray, 400 g, with 8 mm tall walls that hold the
         fork in place: two short clamps on each side (handle and head) with 4 mm of clearance,
         and an end stop at each end with 5 mm. The 3.2 cm gap between the clamps is where the
         fingers hold the handle, so the opening jaw clears them. Body frame: origin at the
         tray's centre, the seated fork's grasp point straight above it; +x to the head's end. -->
    <body name="holder" pos="-0.08 0 0.003">
      <freejoint name="holder"/>
      <geom name="holder_tray" class="object" type="box" size="0.088 0.03 0.003" mass="0.3"
            material="holder"/>
      <!-- handle clamp: x in [-0.042, -0.016], inner faces at |y| = 0.015 -->
      <geom name="holder_handle_wall_l" class="object" type="box" size="0.013 0.003 0.004"
            pos="-0.029 0.018 0.007" mass="0.01" material="holder_wall"/>
      <geom name="holder_handle_wall_r" class="object" type="box" size="0.013 0.003 0.004"
            pos="-0.029 -0.018 0.007" mass="0.01" material="holder_wall"/>
      <!-- head clamp: x in [0.016, 0.042], inner faces at |y| = 0.0185 -->
      <geom name="holder_head_wall_l" class="object" type="box" size="0.013 0.003 0.004"
            pos="0.029 0.0215 0.007" mass="0.01" material="holder_wall"/>
      <geom name="holder_head_wall_r" class="object" type="box" size="0.013 0.003 0.004"
            pos="0.029 -0.0215 0.007" mass="0.01" material="holder_wall"/>
      <!-- end stops: inner faces at x = -0.080 and +0.080 -->
      <geom name="holder_handle_end" class="object" type="box" size="0.003 0.02 0.004"
            pos="-0.083 0 0.007" mass="0.01" material="holder_wall"/>
      <geom name="holder_head_end" class="object" type="box" size="0.003 0.024 0.004"
            pos="0.083 0 0.007" mass="0.01" material="holder_wall"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.08 0 0.008 1 0 0 0  -0.08 0 0.003 1 0 0 0"/>
  </keyframe>
</mujoco>
