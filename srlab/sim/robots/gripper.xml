<!-- Floating parallel-jaw gripper with a wrist camera, driven through a mocap weld.

Frames: the gripper body's origin is the tool centre point (TCP), halfway between the finger
pads and 1 cm above their lower ends; its z axis points up. The fingers close along the body's
y axis. Only translation and yaw are ever commanded: the weld holds roll and pitch at zero.
-->
<mujoco model="gripper">
  <default>
    <default class="gripper">
      <geom contype="1" conaffinity="1" group="2" rgba="0.25 0.25 0.28 1"/>
      <default class="gripper_visual">
        <geom contype="0" conaffinity="0" group="1" density="0"/>
      </default>
      <default class="finger_pad">
        <!-- condim 4 adds torsional friction so a grasped object does not spin about the
             pad normal; elliptic cones and impratio (set in the scene) keep the grip from
             creeping. -->
        <geom condim="4" friction="1 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001"
              rgba="0.15 0.15 0.15 1" priority="1"/>
      </default>
      <default class="finger_joint">
        <joint type="slide" range="0 0.04" damping="5" armature="0.01"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="gripper_target" mocap="true" pos="0 0 0.15"/>
    <body name="gripper" childclass="gripper" pos="0 0 0.15" gravcomp="1">
      <freejoint name="gripper_free"/>
      <inertial pos="0 0 0.1" mass="0.6" diaginertia="0.002 0.002 0.002"/>
      <!-- The palm sits above the camera and the fingers are long and thin, so the camera,
           mounted 4 cm behind and 5 cm beside the fingers, under the palm's end, and looking
           straight down, sees past them in every direction. Beside rather than centred: at a
           later stage's bottleneck the held object hangs straight above its target (the blade
           over the slot, the hammer's head over the button), and a centred camera saw little
           of the target round it (12 to 16 pixels for hammer and cut; now 96 and 58). -->
      <geom name="palm" type="box" size="0.012 0.058 0.008" pos="0 0 0.118"/>
      <geom name="wrist" type="box" size="0.012 0.012 0.03" pos="0 0 0.156"/>
      <geom name="camera_arm" class="gripper_visual" type="box" size="0.022 0.006 0.004"
            pos="-0.02 0.05 0.106"/>
      <geom name="camera_body" class="gripper_visual" type="box" size="0.012 0.014 0.01"
            pos="-0.045 0.05 0.1" rgba="0.1 0.1 0.1 1"/>
      <!-- A 100 degree field of view: from the start pose, 15 cm above the table, it sees the
           whole 30 x 20 cm placement area, and after a lift it still sees most of the table,
           so the next stage's object is in view wherever it was placed. Image up is the
           gripper's +x. -->
      <camera name="wrist" pos="-0.04 0.05 0.09" xyaxes="0 -1 0 1 0 0" fovy="100"/>
      <site name="tcp" size="0.004" rgba="1 0 0 0" group="3"/>
      <body name="left_finger" gravcomp="1">
        <joint name="left_finger" class="finger_joint" axis="0 1 0"/>
        <geom name="left_finger_link" type="box" size="0.004 0.003 0.034" pos="0 0.012 0.076"/>
        <geom name="left_pad" class="finger_pad" type="box" size="0.008 0.005 0.026"
              pos="0 0.011 0.016"/>
      </body>
      <body name="right_finger" gravcomp="1">
        <joint name="right_finger" class="finger_joint" axis="0 -1 0"/>
        <geom name="right_finger_link" type="box" size="0.004 0.003 0.034" pos="0 -0.012 0.076"/>
        <geom name="right_pad" class="finger_pad" type="box" size="0.008 0.005 0.026"
              pos="0 -0.011 0.016"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <weld name="gripper_mocap" body1="gripper" body2="gripper_target" solref="0.01 1"/>
  </equality>

  <actuator>
    <!-- Position servos: a closing target of 0 on an object several cm wide squeezes it with
         kp * opening, bounded by forcerange. -->
    <position name="left_finger" joint="left_finger" kp="300" ctrlrange="0 0.04"
              forcerange="-8 8"/>
    <position name="right_finger" joint="right_finger" kp="300" ctrlrange="0 0.04"
              forcerange="-8 8"/>
  </actuator>
</mujoco>
