<!--
  The glovebox world. World frame: origin at the centre of the floor, +x to the operator's
  right, +y away from the operator (into the box), +z up. All lengths in metres.

  Interior: 1.40 m wide (x in [-0.70, 0.70]), 0.90 m deep (y in [-0.45, 0.45]), 1.00 m tall
  (z in [0, 1]); walls 0.02 m thick. The transparent front panel (y = -0.45) carries two glove
  ports (centres x = -0.30 / +0.30, z = 0.50, ring radius 0.11 m) whose gloves hang 0.18 m into
  the box. The posting port is a round opening (inner radius 0.09 m, centre (0.70, 0, 0.40)) in
  the right wall with a sleeve running 0.23 m outwards; a tray inside the port presents the
  canister (top surface z = 0.30). The Gen3 stands on the floor at (0, 0.30, 0) facing the
  operator. The probe holder stands at (-0.55, 0.15); the survey grid covers
  x in [-0.45, 0.05], y in [-0.30, 0.10] on the floor.

  Unsafe surfaces (a contact risks a breach in a real glovebox) are the geoms whose names start
  with wall_, ceiling, panel, glove_ and port_ (sleeve and flange); see glovebox_env/contacts.py.
-->
<mujoco model="glovebox">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast"/>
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
    </default>
  </default>

  <worldbody>
    <light name="ceiling_light" pos="0 0 0.95" dir="0 0 -1" directional="false" diffuse="0.7 0.7 0.7"
           attenuation="1 0 0" castshadow="false"/>
    <light name="front_light" pos="0 -1.5 1.2" dir="0 1 -0.6" directional="true" diffuse="0.4 0.4 0.4"/>

    <camera name="front_camera" pos="0 -1.55 0.75" xyaxes="1 0 0 0 0.35 1" fovy="50"/>
    <camera name="top_camera" pos="0 0 0.97" xyaxes="1 0 0 0 1 0" fovy="90"/>

    <geom name="floor" class="glovebox" pos="0 0 -0.01" size="0.72 0.47 0.01" material="floor_material"/>
    <geom name="ceiling" class="glovebox" pos="0 0 1.01" size="0.72 0.47 0.01"/>
    <geom name="wall_back" class="glovebox" pos="0 0.46 0.5" size="0.72 0.01 0.5"/>
    <geom name="wall_left" class="glovebox" pos="-0.71 0 0.5" size="0.01 0.45 0.5"/>
    <!-- Right wall, built around the square that the posting-port flange fills. -->
    <geom name="wall_right_lower" class="glovebox" pos="0.71 0 0.15" size="0.01 0.45 0.15"/>
    <geom name="wall_right_upper" class="glovebox" pos="0.71 0 0.75" size="0.01 0.45 0.25"/>
    <geom name="wall_right_front" class="glovebox" pos="0.71 -0.275 0.4" size="0.01 0.175 0.1"/>
    <geom name="wall_right_rear" class="glovebox" pos="0.71 0.275 0.4" size="0.01 0.175 0.1"/>
    <geom name="panel" class="glovebox" pos="0 -0.46 0.5" size="0.72 0.01 0.5" material="panel_material"/>

    <!-- Glove ports: the ring and cuff on the panel, and the glove hanging into the box. -->
    <geom name="glove_port_left" class="glovebox" type="cylinder" fromto="-0.3 -0.45 0.5 -0.3 -0.43 0.5"
          size="0.11" material="port_material"/>
    <geom name="glove_left" class="glovebox" type="capsule" fromto="-0.3 -0.42 0.5 -0.3 -0.28 0.41"
          size="0.055" material="glove_material"/>
    <geom name="glove_port_right" class="glovebox" type="cylinder" fromto="0.3 -0.45 0.5 0.3 -0.43 0.5"
          size="0.11" material="port_material"/>
    <geom name="glove_right" class="glovebox" type="capsule" fromto="0.3 -0.42 0.5 0.3 -0.28 0.41"
          size="0.055" material="glove_material"/>

    <!-- Posting port: a 12-sided round opening of inner radius 0.09 m. The flange fills the
         wall's square hole around it; the sleeve runs from the wall outwards along +x. -->
    <frame name="posting_port" pos="0.71 0 0.4">
      <site name="port_center" pos="-0.01 0 0" size="0.01" rgba="0 0.6 1 1" group="4"/>
      <replicate count="12" euler="0.523598775598299 0 0">
        <geom name="port_flange" class="glovebox" pos="0 0 0.1175" size="0.01 0.039 0.0275"
              material="port_material"/>
      </replicate>
      <replicate count="12" euler="0.523598775598299 0 0">
        <geom name="port_sleeve" class="glovebox" pos="0.125 0 0.095" size="0.115 0.027 0.005"
              material="port_material"/>
      </replicate>
    </frame>
    <geom name="port_tray" class="glovebox" pos="0.61 0 0.29" size="0.09 0.1 0.01" material="port_material"/>

    <!-- Probe holder: a post with a cup (inner half-width 0.034 m, floor at z = 0.20). -->
    <frame name="probe_holder" pos="-0.55 0.15 0">
      <site name="holder_slot" pos="0 0 0.25" size="0.01" rgba="0 0.6 1 1" group="4"/>
      <geom name="holder_post" class="glovebox" pos="0 0 0.095" size="0.02 0.02 0.095" material="port_material"/>
      <geom name="holder_cup_floor" class="glovebox" pos="0 0 0.195" size="0.044 0.044 0.005" material="port_material"/>
      <geom name="holder_cup_front" class="glovebox" pos="0 -0.039 0.225" size="0.044 0.005 0.025" material="port_material"/>
      <geom name="holder_cup_rear" class="glovebox" pos="0 0.039 0.225" size="0.044 0.005 0.025" material="port_material"/>
      <geom name="holder_cup_left" class="glovebox" pos="-0.039 0 0.225" size="0.005 0.034 0.025" material="port_material"/>
      <geom name="holder_cup_right" class="glovebox" pos="0.039 0 0.225" size="0.005 0.034 0.025" material="port_material"/>
    </frame>

    <!-- Survey grid region on the floor (visual only; cells are defined by the grid task). -->
    <site name="grid_region" type="box" pos="-0.2 -0.1 0.0005" size="0.25 0.2 0.0005" material="grid_material" group="2"/>
    <!-- Reachable target box for the slave (clamp of the commanded TCP target; invisible). -->
    <site name="slave_workspace" type="box" pos="0.13 0 0.47" size="0.77 0.40 0.45" rgba="0 1 0 0.05" group="5"/>


    <body name="canister" pos="0.61 0 0.3">
      <freejoint name="canister_joint"/>
      <geom name="canister_geom" type="cylinder" fromto="0 0 0 0 0 0.12" size="0.035" mass="0.5"
            rgba="0.85 0.6 0.1 1" friction="1.2 0.02 0.002" condim="4"/>
      <site name="canister_source" pos="0 0 0.06" size="0.005" rgba="1 0 0 1" group="4"/>
    </body>

    <body name="probe" pos="-0.55 0.15 0.25">
      <freejoint name="probe_joint"/>
      <geom name="probe_head" type="cylinder" fromto="0 0 -0.05 0 0 0" size="0.028" mass="0.2"
            rgba="0.9 0.9 0.2 1" friction="1.2 0.02 0.002" condim="4"/>
      <geom name="probe_handle" type="cylinder" fromto="0 0 0 0 0 0.1" size="0.016" mass="0.1"
            rgba="0.15 0.15 0.15 1" friction="1.2 0.02 0.002" condim="4"/>
      <site name="probe_detector" pos="0 0 -0.05" size="0.005" rgba="1 0 0 1" group="4"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- Gen3 home pose q = (0, 0.2618, pi, -2.2689, 0, 0.9599, pi/2), gripper open,
         canister on the port tray, probe in its holder. -->
    <key name="home"
         qpos="0 0.2618 3.14159265358979 -2.2689 0 0.9599 1.5707963267949 0.0425 0.0425
               0.61 0 0.3 1 0 0 0
               -0.55 0.15 0.25 1 0 0 0"
         mpos="0.0013501 -0.2866725 0.4337281" mquat="0.70710548 0.70710808 0 0"
         ctrl="0 0 0 0 0 0 0 0.2618 3.14159265358979 -2.2689 0 0.9599 1.5707963267949 0.0425"/>
  </keyframe>
</mujoco>
