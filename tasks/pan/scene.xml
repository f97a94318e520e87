<!-- pan: grasp the pan by its handle and place it flat on the burner. -->
<mujoco model="pan">
  <include file="../common/world.xml"/>
  <asset>
    <material name="pan" rgba="0.22 0.22 0.25 1"/>
    <material name="pan_inside" rgba="0.45 0.45 0.5 1"/>
    <material name="handle" rgba="0.55 0.3 0.12 1"/>
    <material name="burner" rgba="0.85 0.85 0.82 1"/>
    <material name="burner_ring" rgba="0.85 0.15 0.05 1"/>
    <material name="burner_centre" rgba="0.1 0.1 0.1 1"/>
  </asset>
  <worldbody>
    <!-- A small pan, 104 g: a 10 cm disc 4 mm thick (60 g), a 2 cm rim of 16 wall segments
         (24 g) and a 7 cm wooden handle, 3 cm wide and 1 cm thick (20 g), on +x at rim height.
         The origin is the centre of the base, 2 mm above the table at rest.
         Gripped 7.5 cm from the centre (6 cm from the centre of mass), the pan's weight twists
         the handle about the pads' normal, and a 1 cm thick handle gets only about 2.7 N of
         squeeze from the position-servoed fingers; so the handle has a rubber grip: torsional
         friction 0.04 (the pads have 0.005), with priority 1 like the pads, so the larger of
         the two applies. With 0.03 the held pan still creeps to a few degrees of tilt. -->
    <body name="pan" pos="0.08 0 0.002">
      <freejoint name="pan"/>
      <geom name="pan_base" class="object" type="cylinder" size="0.05 0.002" mass="0.06"
            material="pan"/>
      <geom name="pan_inside" class="object_visual" type="cylinder" size="0.047 0.0002"
            pos="0 0 0.0021" material="pan_inside"/>
      <geom name="pan_rim_0" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.04850 0.00000 0.012" euler="0 0 0.00000" mass="0.0015" material="pan"/>
      <geom name="pan_rim_1" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.04481 0.01856 0.012" euler="0 0 0.39270" mass="0.0015" material="pan"/>
      <geom name="pan_rim_2" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.03429 0.03429 0.012" euler="0 0 0.78540" mass="0.0015" material="pan"/>
      <geom name="pan_rim_3" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.01856 0.04481 0.012" euler="0 0 1.17810" mass="0.0015" material="pan"/>
      <geom name="pan_rim_4" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.00000 0.04850 0.012" euler="0 0 1.57080" mass="0.0015" material="pan"/>
      <geom name="pan_rim_5" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.01856 0.04481 0.012" euler="0 0 1.96350" mass="0.0015" material="pan"/>
      <geom name="pan_rim_6" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.03429 0.03429 0.012" euler="0 0 2.35619" mass="0.0015" material="pan"/>
      <geom name="pan_rim_7" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.04481 0.01856 0.012" euler="0 0 2.74889" mass="0.0015" material="pan"/>
      <geom name="pan_rim_8" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.04850 0.00000 0.012" euler="0 0 3.14159" mass="0.0015" material="pan"/>
      <geom name="pan_rim_9" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.04481 -0.01856 0.012" euler="0 0 3.53429" mass="0.0015" material="pan"/>
      <geom name="pan_rim_10" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.03429 -0.03429 0.012" euler="0 0 3.92699" mass="0.0015" material="pan"/>
      <geom name="pan_rim_11" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.01856 -0.04481 0.012" euler="0 0 4.31969" mass="0.0015" material="pan"/>
      <geom name="pan_rim_12" class="object" type="box" size="0.0015 0.0097 0.01" pos="-0.00000 -0.04850 0.012" euler="0 0 4.71239" mass="0.0015" material="pan"/>
      <geom name="pan_rim_13" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.01856 -0.04481 0.012" euler="0 0 5.10509" mass="0.0015" material="pan"/>
      <geom name="pan_rim_14" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.03429 -0.03429 0.012" euler="0 0 5.49779" mass="0.0015" material="pan"/>
      <geom name="pan_rim_15" class="object" type="box" size="0.0015 0.0097 0.01" pos="0.04481 -0.01856 0.012" euler="0 0 5.89049" mass="0.0015" material="pan"/>
      <geom name="pan_handle" class="object" type="box" size="0.035 0.015 0.005"
            pos="0.085 0 0.015" mass="0.02" priority="1" friction="1 0.04 0.0001"
            material="handle"/>
    </body>
    <!-- The burner: a 17 cm pale disc, 6 mm tall, 500 g, with a red-hot ring (radius 4.5 to
         6 cm) and a dark centre painted on top, and a dark mark on its +y edge that makes its
         yaw visible (the place bottleneck is fixed in its frame). It is 3.5 cm wider than the
         pan all round, so with the pan held over it the wrist camera still sees its edges
         beside the fingers. -->
    <body name="burner" pos="-0.1 0 0.003">
      <freejoint name="burner"/>
      <geom name="burner" class="object" type="cylinder" size="0.085 0.003" mass="0.5"
            material="burner"/>
      <geom name="burner_ring" class="object_visual" type="cylinder" size="0.06 0.0002"
            pos="0 0 0.0031" material="burner_ring"/>
      <geom name="burner_centre" class="object_visual" type="cylinder" size="0.045 0.0002"
            pos="0 0 0.0033" material="burner_centre"/>
      <geom name="burner_mark" class="object_visual" type="box" size="0.018 0.01 0.0005"
            pos="0 0.073 0.0031" material="burner_centre"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.08 0 0.002 1 0 0 0  -0.1 0 0.003 1 0 0 0"/>
  </keyframe>
</mujoco>
