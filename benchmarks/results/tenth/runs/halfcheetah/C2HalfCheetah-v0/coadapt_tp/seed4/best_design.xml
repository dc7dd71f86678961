<mujoco model="cheetah">
  <compiler settotalmass="-1" angle="radian" inertiafromgeom="true"/>

  <option timestep="0.01" gravity="0 0 -9.81"/>

  <size nstack="300000" nuser_geom="1"/>

  <default>
    <joint solimplimit="0 0.8 0.03" stiffness="8" armature="0.1" damping="0.01" limited="true"/>
    <geom conaffinity="0" friction="0.4 0.1 0.1" solimp="0 0.8 0.01" rgba="0.8 0.6 0.4 1"/>
    <motor ctrlrange="-1 1" ctrllimited="true"/>
  </default>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="1 1 1" rgb2="0 0 0" width="100" height="100"/>
    <texture type="cube" name="texgeom" builtin="flat" mark="cross" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4" markrgb="1 1 1" width="127" height="1278"/>
    <texture type="2d" name="texplane" builtin="checker" rgb1="0 0 0" rgb2="0.8 0.8 0.8" width="100" height="100"/>
    <material name="MatPlane" texture="texplane" texrepeat="60 60" specular="1" shininess="1" reflectance="0.5"/>
    <material name="geom" texture="texgeom" texuniform="true"/>
  </asset>

  <worldbody>
    <geom name="floor" size="40 40 40" type="plane" conaffinity="1" rgba="0.8 0.9 0.8 1" density="584.4309855686946" material="MatPlane"/>
    <light pos="0 0 1.3" dir="-0 0 -1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional"/>
    <body name="torso" pos="0 0 0.8860178541990683">
      <joint name="rootx" type="slide" stiffness="0" armature="0" damping="0" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" stiffness="0" armature="0" damping="0" limited="false"/>
      <joint name="rooty" stiffness="0" armature="0" damping="0" axis="0 1 0" limited="false"/>
      <geom name="torso" size="0.046" fromto="-0.5 0 0 0.5 0 0" type="capsule" density="584.4309855686946"/>
      <geom name="head" size="0.046 0.15" pos="0.6 0 0.1" axisangle="0 1 0 0.87" type="capsule" density="584.4309855686946"/>
      <camera name="track" xyaxes="1 0 0 0 0 1" pos="0 -3 0.3" mode="trackcom"/>
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" stiffness="240" range="-0.52 1.05" damping="6" axis="0 1 0"/>
        <geom name="bthigh" size="0.046 0.21664442178312343" pos="0.14940994605732652 0 -0.19423292987452448" axisangle="0 1 0 -3.8" type="capsule" density="584.4309855686946"/>
        <body name="bshin" pos="0.23905591369172244 0 -0.3735248651433163">
          <joint name="bshin" stiffness="180" range="-0.785 0.785" damping="4.5" axis="0 1 0"/>
          <geom name="bshin" size="0.046 0.118862538702777" pos="-0.11093836945592521 0 -0.055469184727962605" axisangle="0 1 0 -2.03" type="capsule" rgba="0.9 0.6 0.6 1" density="584.4309855686946"/>
          <body name="bfoot" pos="-0.22187673891185042 0 -0.11093836945592521">
            <joint name="bfoot" stiffness="120" range="-0.4 0.785" damping="3" axis="0 1 0"/>
            <geom name="bfoot" size="0.046 0.13987626973112377" pos="0.04464136268014588 0 -0.14434040599913836" axisangle="0 1 0 -0.27" type="capsule" rgba="0.9 0.6 0.6 1" density="584.4309855686946"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" stiffness="180" range="-1 0.7" damping="4.5" axis="0 1 0"/>
        <geom name="fthigh" size="0.046 0.1953744081444157" pos="-0.10282863586548195 0 -0.17627766148368335" axisangle="0 1 0 0.52" type="capsule" density="584.4309855686946"/>
        <body name="fshin" pos="-0.2056572717309639 0 -0.3525553229673667">
          <joint name="fshin" stiffness="120" range="-1.2 0.87" damping="3" axis="0 1 0"/>
          <geom name="fshin" size="0.046 0.1541729428575273" pos="0.09454001212961581 0 -0.1309015552563911" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="584.4309855686946"/>
          <body name="ffoot" pos="0.18908002425923162 0 -0.2618031105127822">
            <joint name="ffoot" stiffness="60" range="-0.5 0.5" damping="1.5" axis="0 1 0"/>
            <geom name="ffoot" size="0.046 0.08150574937494261" pos="0.05239655316960595 0 -0.08150574937494261" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="584.4309855686946"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="bthigh" joint="bthigh" gear="120"/>
    <motor name="bshin" joint="bshin" gear="90"/>
    <motor name="bfoot" joint="bfoot" gear="60"/>
    <motor name="fthigh" joint="fthigh" gear="120"/>
    <motor name="fshin" joint="fshin" gear="60"/>
    <motor name="ffoot" joint="ffoot" gear="30"/>
  </actuator>
</mujoco>
