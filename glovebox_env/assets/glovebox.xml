<!--
  The glovebox world. World frame: origin at the centre of the floor, +x to the operator's
  right, +y away from the operator (into the box), +z up. All lengths in metres.

  Interior: 1.20 m wide (x in [-0.60, 0.60]), 0.80 m deep (y in [-0.40, 0.40]), 0.90 m tall
  (z in [0, 0.90]); walls 0.02 m thick. The transparent front panel (y = -0.40) carries two
  glove ports (centres x = -0.28 / +0.28, z = 0.50, ring radius 0.10 m) whose gloves hang
  0.16 m into the box. The posting port is a round opening (inner radius 0.09 m, centre
  (0.60, 0, 0.31)) in the right wall with a sleeve running 0.23 m outwards; a tray inside the
  port (top surface z = 0.22, x in [0.42, 0.60]) presents the canister. The Gen3 stands on the
  floor at (0, 0.25, 0) facing the operator. The probe holder stands at (-0.45, 0.15) with its
  cup floor at z = 0.20; the survey grid covers x in [-0.30, 0.10], y in [-0.15, 0.08] on the
  floor.

  Unsafe surfaces (a contact risks a breach in a real glovebox) are the geoms whose names start
  with wall_, ceiling, panel, glove_ and port_ (sleeve and flange); see glovebox_env/sim/contacts.py.
-->
<mujoco model="glovebox">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <size memory="8M"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>

  <!-- The arm: its base is mounted at (0, 0.30, 0), facing the operator (-y). -->
  <include file="gen3.xml"/>

  <asset>
    <texture name="floor_texture" type="2d" builtin="checker" rgb1="0.55 0.57 0.6" rgb2="0.5 0.52 0.55"
             width="256" height="256"/>
    <material name="floor_material" texture="floor_texture" texrepeat="6 4"/>
    <material name="wall_material" rgba="0.82 0.84 0.86 1"/>
    <material name="panel_material" rgba="0.7 0.85 0.95 0.15"/>
    <material name="glove_material" rgba="0.1 0.1 0.12 1"/>
    <material name="port_material" rgba="0.55 0.55 0.6 1"/>
    <material name="grid_material" rgba="0.9 0.8 0.2 0.35"/>
  </asset>

  <default>
    <default class="glovebox">
      <geom type="box" material="wall_material" contype="1" conaffinity="1" group="1"/>
      <!-- What is drawn of a face that collides as a plane: the slab, no contacts. -->
      <default class="glovebox_visual">
        <geom contype="0" conaffinity="0"/>
      </default>
      <!-- A face that collides as a plane: the half-space behind the inner surface, not drawn. -->
      <default class="glovebox_face">
        <geom type="plane" size="0.6 0.45 0.05" group="3" rgba="0 0 0 0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="ceiling_light" pos="0 0 0.95" dir="0 0 -1" directional="false" diffuse="0.7 0.7 0.7"
           attenuation="1 0 0" castshadow="false"/>
    <light name="front_light" pos="0 -1.5 1.2" dir="0 1 -0.6" directional="true" diffuse="0.4 0.4 0.4"/>

    <camera name="front_camera" pos="0 -1.45 0.72" xyaxes="1 0 0 0 0.35 1" fovy="50"/>
    <camera name="top_camera" pos="0 0 0.88" xyaxes="1 0 0 0 1 0" fovy="90"/>

    <!-- Floor, ceiling, back wall, left wall and front panel collide as planes at their inner
         faces: nothing reaches behind them, and MuJoCo tests a plane against each moving geom in
         closed form, where five large boxes would send every moving geom through a
         bounding-volume search of the world's geoms on every physics step. The slabs are
         drawn as before. The right wall, with the posting port in it, stays boxes.

         The other fixed parts (right wall, glove ports, posting port, tray, probe holder) sit in
         bodies of their own without joints. Such bodies are fixed to the world as its own geoms
         are, and never collide with it or with each other, but MuJoCo's broad phase sorts
         them by their own bounding boxes: a moving part is only tested against the fixed parts
         it comes near. Left in the world body, they made one bounding box around the whole
         box, and every moving body went through a search of their geoms on every physics step. -->
    <geom name="visual_floor" class="glovebox_visual" pos="0 0 -0.01" size="0.62 0.42 0.01" material="floor_material"/>
    <geom name="visual_ceiling" class="glovebox_visual" pos="0 0 0.91" size="0.62 0.42 0.01"/>
    <geom name="visual_wall_back" class="glovebox_visual" pos="0 0.41 0.45" size="0.62 0.01 0.45"/>
    <geom name="visual_wall_left" class="glovebox_visual" pos="-0.61 0 0.45" size="0.01 0.4 0.45"/>
    <geom name="floor" class="glovebox_face" pos="0 0 0" zaxis="0 0 1"/>
    <geom name="ceiling" class="glovebox_face" pos="0 0 0.9" zaxis="0 0 -1"/>
    <geom name="wall_back" class="glovebox_face" pos="0 0.4 0.45" zaxis="0 -1 0"/>
    <geom name="wall_left" class="glovebox_face" pos="-0.6 0 0.45" zaxis="1 0 0"/>
    <!-- Right wall, built around the square that the posting-port flange fills. -->
    <body name="right_wall">
      <geom name="wall_right_lower" class="glovebox" pos="0.61 0 0.105" size="0.01 0.4 0.105"/>
      <geom name="wall_right_upper" class="glovebox" pos="0.61 0 0.655" size="0.01 0.4 0.245"/>
      <geom name="wall_right_front" class="glovebox" pos="0.61 -0.25 0.31" size="0.01 0.15 0.1"/>
      <geom name="wall_right_rear" class="glovebox" pos="0.61 0.25 0.31" size="0.01 0.15 0.1"/>
    </body>
    <geom name="visual_panel" class="glovebox_visual" pos="0 -0.41 0.45" size="0.62 0.01 0.45" material="panel_material"/>
    <geom name="panel" class="glovebox_face" pos="0 -0.4 0.45" zaxis="0 1 0"/>

    <!-- Glove ports: the ring and cuff on the panel, and the glove hanging into the box. -->
    <body name="glove_port_left_mount">
      <geom name="glove_port_left" class="glovebox" type="cylinder" fromto="-0.28 -0.40 0.5 -0.28 -0.38 0.5"
            size="0.10" material="port_material"/>
      <geom name="glove_left" class="glovebox" type="capsule" fromto="-0.28 -0.37 0.5 -0.28 -0.24 0.42"
            size="0.05" material="glove_material"/>
    </body>
    <body name="glove_port_right_mount">
      <geom name="glove_port_right" class="glovebox" type="cylinder" fromto="0.28 -0.40 0.5 0.28 -0.38 0.5"
            size="0.10" material="port_material"/>
      <geom name="glove_right" class="glovebox" type="capsule" fromto="0.28 -0.37 0.5 0.28 -0.24 0.42"
            size="0.05" material="glove_material"/>
    </body>

    <!-- Posting port: a 12-sided round opening of inner radius 0.09 m. The flange fills the
         wall's square hole around it; the sleeve runs from the wall outwards along +x. -->
    <body name="posting_port_flange">
      <frame name="posting_port" pos="0.61 0 0.31">
        <site name="port_center" pos="-0.01 0 0" size="0.01" rgba="0 0.6 1 1" group="4"/>
        <replicate count="12" euler="0.523598775598299 0 0">
          <geom name="port_flange" class="glovebox" pos="0 0 0.1175" size="0.01 0.039 0.0275"
                material="port_material"/>
        </replicate>
      </frame>
    </body>
    <body name="posting_port_sleeve">
      <frame pos="0.61 0 0.31">
        <replicate count="12" euler="0.523598775598299 0 0">
          <geom name="port_sleeve" class="glovebox" pos="0.125 0 0.095" size="0.115 0.027 0.005"
                material="port_material"/>
        </replicate>
      </frame>
    </body>
    <body name="port_tray_mount">
      <geom name="port_tray" class="glovebox" pos="0.51 0 0.21" size="0.09 0.1 0.01" material="port_material"/>
    </body>

    <body name="probe_holder">
      <frame pos="-0.45 0.15 0">
        <site name="holder_slot" pos="0 0 0.25" size="0.01" rgba="0 0.6 1 1" group="4"/>
        <geom name="holder_post" class="glovebox" pos="0 0 0.095" size="0.02 0.02 0.095" material="port_material"/>
        <geom name="holder_cup_floor" class="glovebox" pos="0 0 0.195" size="0.044 0.044 0.005" material="port_material"/>
        <geom name="holder_cup_front" class="glovebox" pos="0 -0.039 0.225" size="0.044 0.005 0.025" material="port_material"/>
        <geom name="holder_cup_rear" class="glovebox" pos="0 0.039 0.225" size="0.044 0.005 0.025" material="port_material"/>
        <geom name="holder_cup_left" class="glovebox" pos="-0.039 0 0.225" size="0.005 0.034 0.025" material="port_material"/>
        <geom name="holder_cup_right" class="glovebox" pos="0.039 0 0.225" size="0.005 0.034 0.025" material="port_material"/>
      </frame>
    </body>

    <!-- Survey grid region on the floor (visual only; cells are defined by the grid task). -->
    <site name="grid_region" type="box" pos="-0.1 -0.035 0.0005" size="0.2 0.115 0.0005" material="grid_material" group="2"/>
    <!-- Reachable target box for the slave (clamp of the commanded TCP target; invisible). -->
    <!-- x in [-0.55, 0.80] (into the sleeve), y in [-0.35, 0.35], z in [0.02, 0.85]. -->
    <site name="slave_workspace" type="box" pos="0.125 0 0.435" size="0.675 0.35 0.415" rgba="0 1 0 0.05" group="5"/>


    <body name="canister" pos="0.5 0 0.22">
      <freejoint name="canister_joint"/>
      <geom name="canister_geom" type="cylinder" fromto="0 0 0 0 0 0.12" size="0.035" mass="0.5"
            rgba="0.85 0.6 0.1 1" friction="1.2 0.02 0.002" condim="4"/>
      <site name="canister_source" pos="0 0 0.06" size="0.005" rgba="1 0 0 1" group="4"/>
    </body>

    <body name="probe" pos="-0.45 0.15 0.25">
      <freejoint name="probe_joint"/>
      <geom name="probe_head" type="cylinder" fromto="0 0 -0.05 0 0 0" size="0.028" mass="0.2"
            rgba="0.9 0.9 0.2 1" friction="1.2 0.02 0.002" condim="4"/>
      <!-- The handle is a capsule over the same 0-0.1 m, radius 16 mm: the finger pads grip
           its straight part (0.016-0.084 m) as they would a cylinder's side. MuJoCo collides a
           capsule with a box in closed form; a cylinder needs its general convex search, on
           every physics step that the probe is held. -->
      <geom name="probe_handle" type="capsule" fromto="0 0 0.016 0 0 0.084" size="0.016" mass="0.1"
            rgba="0.15 0.15 0.15 1" friction="1.2 0.02 0.002" condim="4"/>
      <site name="probe_detector" pos="0 0 -0.05" size="0.005" rgba="1 0 0 1" group="4"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- Gen3 home pose q = (0, 0.2618, pi, -2.2689, 0, 0.9599, pi/2), gripper open,
         canister on the port tray, probe in its holder. -->
    <key name="home"
         qpos="0 0.2618 3.14159265358979 -2.2689 0 0.9599 1.5707963267949 0.0425 0.0425
               0.5 0 0.22 1 0 0 0
               -0.45 0.15 0.25 1 0 0 0"
         mpos="0.0013501 -0.3366725 0.4337281" mquat="0.70710548 0.70710808 0 0"
         ctrl="0 0 0 0 0 0 0 0 0 0 0 0 0 0.0425"/>
  </keyframe>
</mujoco>
