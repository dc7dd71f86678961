<mujoco model="ant">
  <compiler angle="degree" inertiafromgeom="true"/>

  <option timestep="0.01" integrator="RK4"/>

  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="0" friction="1 0.5 0.5" margin="0.01" rgba="0.8 0.6 0.4 1" density="5"/>
  </default>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="1 1 1" rgb2="0 0 0" width="100" height="100"/>
    <texture type="cube" name="texgeom" builtin="flat" mark="cross" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4" markrgb="1 1 1" width="127" height="1278"/>
    <texture type="2d" name="texplane" builtin="checker" rgb1="0 0 0" rgb2="0.8 0.8 0.8" width="100" height="100"/>
    <material name="MatPlane" texture="texplane" texrepeat="60 60" specular="1" shininess="1" reflectance="0.5"/>
    <material name="geom" texture="texgeom" texuniform="true"/>
  </asset>

  <worldbody>
    <geom name="floor" size="40 40 40" type="plane" conaffinity="1" rgba="0.8 0.9 0.8 1" material="MatPlane"/>
    <light pos="0 0 1.3" dir="-0 0 -1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional"/>
    <body name="torso" pos="0 0 0.8303432613124526">
      <joint name="root" type="free" margin="0.01" armature="0" damping="0" limited="false"/>
      <geom name="torso_geom" size="0.25"/>
      <camera name="track" xyaxes="1 0 0 0 0 1" pos="0 -3 0.3" mode="trackcom"/>
      <body name="front_left_leg">
        <geom name="aux_1_geom" size="0.08" fromto="0 0 0 0.2 0.2 0" type="capsule"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" range="-30 30"/>
          <geom name="left_leg_geom" size="0.08" fromto="0 0 0 0.18034376641642624 0.18034376641642624 0" type="capsule"/>
          <body pos="0.18034376641642624 0.18034376641642624 0">
            <joint name="ankle_1" range="30 70" axis="-1 1 0"/>
            <geom name="left_ankle_geom" size="0.08" fromto="0 0 0 0.5136225297933562 0.5136225297933562 0" type="capsule"/>
          </body>
        </body>
      </body>
      <body name="front_right_leg">
        <geom name="aux_2_geom" size="0.08" fromto="0 0 0 -0.2 0.2 0" type="capsule"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" range="-30 30"/>
          <geom name="right_leg_geom" size="0.08" fromto="0 0 0 -0.29959764135811773 0.29959764135811773 0" type="capsule"/>
          <body pos="-0.29959764135811773 0.29959764135811773 0">
            <joint name="ankle_2" range="-70 -30" axis="1 1 0"/>
            <geom name="right_ankle_geom" size="0.08" fromto="0 0 0 -0.24657937758804574 0.24657937758804574 0" type="capsule"/>
          </body>
        </body>
      </body>
      <body name="back_leg">
        <geom name="aux_3_geom" size="0.08" fromto="0 0 0 -0.2 -0.2 0" type="capsule"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" range="-30 30"/>
          <geom name="back_leg_geom" size="0.08" fromto="0 0 0 -0.29669481894758293 -0.29669481894758293 0" type="capsule"/>
          <body pos="-0.29669481894758293 -0.29669481894758293 0">
            <joint name="ankle_3" range="-70 -30" axis="-1 1 0"/>
            <geom name="third_ankle_geom" size="0.08" fromto="0 0 0 -0.4072744640677021 -0.4072744640677021 0" type="capsule"/>
          </body>
        </body>
      </body>
      <body name="right_back_leg">
        <geom name="aux_4_geom" size="0.08" fromto="0 0 0 0.2 -0.2 0" type="capsule"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" range="-30 30"/>
          <geom name="rightback_leg_geom" size="0.08" fromto="0 0 0 0.29813720103956004 -0.29813720103956004 0" type="capsule"/>
          <body pos="0.29813720103956004 -0.29813720103956004 0">
            <joint name="ankle_4" range="30 70" axis="1 1 0"/>
            <geom name="fourth_ankle_geom" size="0.08" fromto="0 0 0 0.2266746923219426 -0.2266746923219426 0" type="capsule"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor joint="hip_4" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="ankle_4" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="hip_1" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="ankle_1" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="hip_2" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="ankle_2" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="hip_3" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
    <motor joint="ankle_3" ctrlrange="-1 1" ctrllimited="true" gear="150"/>
  </actuator>

  <custom>
    <numeric name="init_qpos" size="15" data="0 0 0.55 1 0 0 0 0 1 0 -1 0 -1 0 1"/>
  </custom>
</mujoco>
