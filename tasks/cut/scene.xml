<!-- cut: grasp the knife by its handle, lower its blade down through the toy vegetable's slot.

Frames: the knife's origin is the middle of its length, on the table; its +x points from the
handle to the blade tip. The vegetable's origin is the centre of its bottom; its slot runs along
its x axis. -->
<mujoco model="cut">
  <include file="../common/world.xml"/>
  <asset>
    <material name="blade" rgba="0.78 0.8 0.84 1" specular="0.3"/>
    <material name="handle" rgba="0.12 0.3 0.6 1"/>
    <material name="foot" rgba="0.2 0.2 0.22 1"/>
    <material name="veg" rgba="0.95 0.5 0.1 1"/>
    <material name="veg_base" rgba="0.85 0.4 0.08 1"/>
    <material name="stalk" rgba="0.2 0.6 0.2 1"/>
  </asset>
  <worldbody>
    <!-- A 16 cm toy knife, 46 g: an 8 cm blade (2 mm thick, 3 cm tall, 10 g) whose edge stands
         8 mm above the table, and a chunky 8 cm handle (2.4 cm wide, 1.8 cm tall, 22 g: the
         position-servo fingers squeeze with kp x opening, so a thin handle would be held with
         well under 1 N) on a flat foot (7 x 4 x 2 cm, 14 g) that keeps the blade vertical and
         clear of the table. Centre of mass 2.3 cm behind the handle's front end, where it is
         grasped; the handle is rubber (torsional friction). -->
    <body name="knife" pos="0.08 0 0">
      <freejoint name="knife"/>
      <geom name="blade" class="object" type="box" size="0.04 0.001 0.015" pos="0.04 0 0.023"
            mass="0.01" material="blade"/>
      <geom name="handle" class="object" type="box" size="0.04 0.012 0.009" pos="-0.04 0 0.029"
            mass="0.022" friction="1 0.03 0.0001" material="handle"/>
      <geom name="foot" class="object" type="box" size="0.035 0.02 0.01" pos="-0.04 0 0.01"
            mass="0.014" material="foot"/>
    </body>
    <!-- A toy vegetable, 5 cm long, 3.2 cm wide, 3.6 cm tall, 60 g: two halves (1.2 cm wide, 3 cm
         tall) on a 6 mm base, an 8 mm slot between them along x (the blade is 2 mm: 3 mm
         clearance each side), with a green stalk on +x. -->
    <body name="vegetable" pos="-0.08 0 0">
      <freejoint name="vegetable"/>
      <geom name="veg_base" class="object" type="box" size="0.025 0.016 0.003" pos="0 0 0.003"
            mass="0.012" material="veg_base"/>
      <geom name="veg_left" class="object" type="box" size="0.025 0.006 0.015"
            pos="0 0.01 0.021" mass="0.024" material="veg"/>
      <geom name="veg_right" class="object" type="box" size="0.025 0.006 0.015"
            pos="0 -0.01 0.021" mass="0.024" material="veg"/>
      <geom name="stalk" class="object_visual" type="box" size="0.004 0.012 0.004"
            pos="0.029 0 0.03" material="stalk"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.08 0 0 1 0 0 0  -0.08 0 0 1 0 0 0"/>
  </keyframe>
</mujoco>
