<!-- A 7-DoF arm with KUKA LWR-like link lengths (shoulder 0.31 m, upper arm 0.40 m, forearm
     0.39 m, flange 0.078 m) and a two-finger parallel gripper. The world builder
     (robot/exec/src/mujoco_world.cc) inserts the scene's objects at the marked comments and moves
     the base to the manipulator's scene pose. Timestep 2 ms; the controller runs every 5 steps. -->
<mujoco model="roar-arm7">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="Euler" cone="elliptic" solver="Newton" iterations="20"
          tolerance="1e-8" noslip_iterations="0"/>
  <size nconmax="400" njmax="1200"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <!-- Arm and gripper: collide with objects (type 1) and fixed ones (type 4: the table, the
         floor) but not with each other (type 2). See robot/exec/src/mujoco_world.cc. -->
    <default class="arm">
      <geom contype="2" conaffinity="5" rgba="0.9 0.5 0.1 1" condim="3" friction="1 0.005 0.0001"/>
      <joint damping="40" armature="0.2" limited="true"/>
    </default>
    <default class="finger">
      <geom contype="2" conaffinity="5" rgba="0.2 0.2 0.2 1" condim="4" friction="1.5 0.01 0.001"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
      <joint type="slide" damping="5" armature="0.01" range="0 0.045"/>
    </default>
    <!-- Objects: collide with everything; contacts are reported 2 mm before they touch. -->
    <default class="object">
      <geom contype="1" conaffinity="7" condim="4" friction="1 0.01 0.001" margin="0.002"
            gap="0.002" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.4 -0.6 2.0" dir="0 0.3 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.6 0.6 0.6 1" contype="4"
          conaffinity="0"/>
    <body name="base" pos="0 0 0" childclass="arm">
      <geom type="cylinder" size="0.07 0.055" pos="0 0 0.055" mass="4"/>
      <body name="link1" pos="0 0 0.11">
        <joint name="a1" axis="0 0 1" range="-170 170"/>
        <geom type="capsule" fromto="0 0 0.02 0 0 0.2" size="0.06" mass="2.7"/>
        <body name="link2" pos="0 0 0.2">
          <joint name="a2" axis="0 1 0" range="-120 120"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.2" size="0.06" mass="2.7"/>
          <body name="link3" pos="0 0 0.2">
            <joint name="a3" axis="0 0 1" range="-170 170"/>
            <geom type="capsule" fromto="0 0 0.02 0 0 0.2" size="0.055" mass="2.3"/>
            <body name="link4" pos="0 0 0.2">
              <joint name="a4" axis="0 -1 0" range="-120 120"/>
              <geom type="capsule" fromto="0 0 0 0 0 0.19" size="0.055" mass="2.3"/>
              <body name="link5" pos="0 0 0.19">
                <joint name="a5" axis="0 0 1" range="-170 170"/>
                <geom type="capsule" fromto="0 0 0.02 0 0 0.2" size="0.05" mass="1.5"/>
                <body name="link6" pos="0 0 0.2">
                  <joint name="a6" axis="0 1 0" range="-120 120"/>
                  <geom type="sphere" size="0.05" mass="1.0"/>
                  <body name="link7" pos="0 0 0.0">
                    <joint name="a7" axis="0 0 1" range="-170 170"/>
                    <geom type="cylinder" size="0.04 0.015" pos="0 0 0.063" mass="0.3"/>
                    <!-- The hand: palm, two fingers, the tool centre point (TCP). -->
                    <body name="hand" pos="0 0 0.078">
                      <geom name="palm" type="box" size="0.025 0.065 0.02" pos="0 0 0.02"
                            mass="0.5" rgba="0.3 0.3 0.3 1"/>
                      <site name="tcp" pos="0 0 0.075" size="0.005" rgba="1 0 0 1"/>
                      <body name="finger_l" pos="0 0.006 0.04" childclass="finger">
                        <joint name="finger_l" axis="0 1 0"/>
                        <geom name="finger_l" type="box" size="0.01 0.006 0.025" pos="0 0 0.025"
                              mass="0.05"/>
                      </body>
                      <body name="finger_r" pos="0 -0.006 0.04" childclass="finger">
                        <joint name="finger_r" axis="0 -1 0"/>
                        <geom name="finger_r" type="box" size="0.01 0.006 0.025" pos="0 0 0.025"
                              mass="0.05"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <!-- @OBJECTS@ -->
  </worldbody>
  <contact>
    <!-- @CONTACT@ -->
  </contact>
  <equality>
    <!-- @EQUALITY@ -->
  </equality>
  <actuator>
    <!-- Joint position servos; gravity is compensated through qfrc_applied. -->
    <position name="a1" joint="a1" kp="2500" forcerange="-300 300"/>
    <position name="a2" joint="a2" kp="2500" forcerange="-300 300"/>
    <position name="a3" joint="a3" kp="2000" forcerange="-200 200"/>
    <position name="a4" joint="a4" kp="2000" forcerange="-200 200"/>
    <position name="a5" joint="a5" kp="1000" forcerange="-100 100"/>
    <position name="a6" joint="a6" kp="1000" forcerange="-100 100"/>
    <position name="a7" joint="a7" kp="600" forcerange="-60 60"/>
    <position name="finger_l" joint="finger_l" kp="300" forcerange="-15 15"/>
    <position name="finger_r" joint="finger_r" kp="300" forcerange="-15 15"/>
  </actuator>
</mujoco>
