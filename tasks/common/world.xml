<!-- The shared world of every task: physics options, lights and a 140 x 120 cm table whose top
is the plane z = 0. Included by each task's scene.xml.

The table is plain and larger than anything the wrist camera sees from the workspace: a wrist
image must depend only on where the gripper is relative to the objects (the premise of
Self-Replay), so the table may give no cue of where on it the gripper is: no edges in view,
no texture with a period the network could count. For the same reason the key light comes
from straight above: a light from one side shades an object's faces by their world direction,
a cue of the gripper's world yaw that the one demo scene confounds with the object's yaw
(tests/test_world.py turns the whole scene and checks the wrist image stays the same). -->
<mujoco model="world">
  <compiler angle="radian" autolimits="true"/>
  <!-- noslip_iterations: MuJoCo's soft friction lets a held object creep down the pads under
       its weight (a peg 13 mm, the cup 28 mm over 100 returns); the noslip pass removes that
       creep, as real rubber pads hold. -->
  <option timestep="0.002" cone="elliptic" impratio="10" integrator="implicitfast"
          noslip_iterations="3"/>
  <visual>
    <!-- No multisampling and no shadow map: at 64x64 they cost 2x and 60x on a software
         renderer. The wrist image is anti-aliased by supersampling instead (robot.supersample,
         srlab/robot.py), which costs about a quarter more per render and tells millimetres apart. -->
    <quality offsamples="0" shadowsize="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
    <global offwidth="640" offheight="480"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="flat" rgb1="0.55 0.6 0.65" rgb2="0.55 0.6 0.65"
             width="32" height="32"/>
    <material name="table" rgba="0.7 0.58 0.44 1" reflectance="0"/>
  </asset>
  <default>
    <default class="object">
      <geom condim="4" friction="1 0.005 0.0001" solref="0.005 1" solimp="0.95 0.99 0.001"/>
      <default class="object_visual">
        <geom contype="0" conaffinity="0" density="0" group="1"/>
      </default>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="0 0 1.2" dir="0 0 -1" directional="true"
           castshadow="false" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
    <geom name="table" type="box" size="0.7 0.6 0.02" pos="0 0 -0.02" material="table"
          condim="4" friction="1 0.005 0.0001"/>
    <camera name="overview" pos="0.55 -0.55 0.6" xyaxes="0.707 0.707 0 -0.45 0.45 0.77"
            fovy="45"/>
  </worldbody>
</mujoco>
