<!-- hammer: grasp the mallet by its handle, strike the button on its base with the head.

Frames: the hammer's origin is on the table under its grasp point (its centre of mass), +x
toward the head. The base's origin is the centre of its bottom; the button sits at its centre. -->
<mujoco model="hammer">
  <include file="../common/world.xml"/>
  <asset>
    <material name="head" rgba="0.35 0.35 0.38 1" specular="0.3"/>
    <material name="handle" rgba="0.75 0.55 0.3 1"/>
    <material name="grip" rgba="0.1 0.1 0.1 1"/>
    <material name="base" rgba="0.9 0.9 0.85 1"/>
    <material name="housing" rgba="0.2 0.3 0.7 1"/>
    <material name="button" rgba="0.9 0.1 0.1 1"/>
  </asset>
  <default>
    <default class="button_joint">
      <!-- Frictionloss 0.6 N is the latch: the button (gravity-compensated, so nothing loads
           it but the hammer) stays down once struck; the stroke pushes with several newtons. -->
      <joint type="slide" axis="0 0 1" range="-0.012 0" frictionloss="0.6" damping="0.5"
             armature="0.001"/>
    </default>
  </default>
  <worldbody>
    <!-- A 15 cm toy mallet, 65 g: a grey head (3.2 cm face, 4 cm tall, 35 g) standing on its
         face, a 14 cm wooden handle (2.8 cm wide, 1.6 cm tall, 22 g; chunky, because the
         position-servo fingers squeeze with kp x opening) through it, and an 8 g end knob under
         the handle's far end so the handle lies level, 2.2-3.8 cm above the table. Grasped over
         the centre of mass, 4 cm behind the head's axis; rubber grip (torsional friction). -->
    <body name="hammer" pos="0.1 0 0">
      <freejoint name="hammer"/>
      <geom name="head" class="object" type="cylinder" size="0.016 0.02" pos="0.04 0 0.02"
            mass="0.035" material="head"/>
      <geom name="handle" class="object" type="box" size="0.07 0.014 0.008" pos="-0.03 0 0.03"
            mass="0.022" friction="1 0.03 0.0001" material="handle"/>
      <geom name="knob" class="object" type="box" size="0.008 0.014 0.011" pos="-0.092 0 0.011"
            mass="0.008" material="grip"/>
    </body>
    <!-- The target: an 8 x 8 x 2 cm base (200 g) with a 2 cm tall housing on top, four walls round
         a 4.6 x 4.6 cm opening, and in it a red 2.4 cm button standing 3 mm proud of the rim. The
         head's face fits into the opening only within about 7 mm of its centre: off that, it
         lands on the rim and cannot push the button down by more than 3 mm. -->
    <body name="button_base" pos="-0.1 0 0">
      <freejoint name="button_base"/>
      <geom name="base" class="object" type="box" size="0.04 0.04 0.01" pos="0 0 0.01"
            mass="0.2" material="base"/>
      <geom name="wall_px" class="object" type="box" size="0.005 0.033 0.01" pos="0.028 0 0.03"
            mass="0.01" material="housing"/>
      <geom name="wall_nx" class="object" type="box" size="0.005 0.033 0.01" pos="-0.028 0 0.03"
            mass="0.01" material="housing"/>
      <geom name="wall_py" class="object" type="box" size="0.023 0.005 0.01" pos="0 0.028 0.03"
            mass="0.01" material="housing"/>
      <geom name="wall_ny" class="object" type="box" size="0.023 0.005 0.01" pos="0 -0.028 0.03"
            mass="0.01" material="housing"/>
      <!-- Travel 12 mm; the button never touches its own base (parent-child contacts are
           excluded), only the hammer. -->
      <body name="button" pos="0 0 0.033" gravcomp="1">
        <joint name="button" class="button_joint"/>
        <geom name="button" class="object" type="cylinder" size="0.012 0.01" mass="0.005"
              material="button"/>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="0.1 0 0 1 0 0 0  -0.1 0 0 1 0 0 0  0"/>
  </keyframe>
</mujoco>
