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
    <geom name="floor" size="40 40 40" type="plane" conaffinity="1" rgba="0.8 0.9 0.8 1" density="667.3589674093213" material="MatPlane"/>
    <light pos="0 0 1.3" dir="-0 0 -1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional"/>
    <body name="torso" pos="0 0 0.7085539915264488">
      <joint name="rootx" type="slide" stiffness="0" armature="0" damping="0" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" stiffness="0" armature="0" damping="0" limited="false"/>
      <joint name="rooty" stiffness="0" armature="0" damping="0" axis="0 1 0" limited="false"/>
      <geom name="torso" size="0.046" fromto="-0.5 0 0 0.5 0 0" type="capsule" density="667.3589674093213"/>
      <geom name="head" size="0.046 0.15" pos="0.6 0 0.1" axisangle="0 1 0 0.87" type="capsule" density="667.3589674093213"/>
      <camera name="track" xyaxes="1 0 0 0 0 1" pos="0 -3 0.3" mode="trackcom"/>
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" stiffness="240" range="-0.52 1.05" damping="6" axis="0 1 0"/>
        <geom name="bthigh" size="0.046 0.1874078346703549" pos="0.12924678253127928 0 -0.16802081729066304" axisangle="0 1 0 -3.8" type="capsule" density="667.3589674093213"/>
        <body name="bshin" pos="0.20679485205004683 0 -0.32311695632819815">
          <joint name="bshin" stiffness="180" range="-0.785 0.785" damping="4.5" axis="0 1 0"/>
          <geom name="bshin" size="0.046 0.13065421516392312" pos="-0.12194393415299493 0 -0.06097196707649746" axisangle="0 1 0 -2.03" type="capsule" rgba="0.9 0.6 0.6 1" density="667.3589674093213"/>
          <body name="bfoot" pos="-0.24388786830598985 0 -0.12194393415299493">
            <joint name="bfoot" stiffness="120" range="-0.4 0.785" damping="3" axis="0 1 0"/>
            <geom name="bfoot" size="0.046 0.07069628195571688" pos="0.02256264317735645 0 -0.07295254627345253" axisangle="0 1 0 -0.27" type="capsule" rgba="0.9 0.6 0.6 1" density="667.3589674093213"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" stiffness="180" range="-1 0.7" damping="4.5" axis="0 1 0"/>
        <geom name="fthigh" size="0.046 0.14911049171383164" pos="-0.07847920616517455 0 -0.13453578199744207" axisangle="0 1 0 0.52" type="capsule" density="667.3589674093213"/>
        <body name="fshin" pos="-0.1569584123303491 0 -0.26907156399488413">
          <joint name="fshin" stiffness="120" range="-1.2 0.87" damping="3" axis="0 1 0"/>
          <geom name="fshin" size="0.046 0.0891726922753385" pos="0.05468136790468871 0 -0.07571266325264589" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="667.3589674093213"/>
          <body name="ffoot" pos="0.10936273580937741 0 -0.15142532650529178">
            <joint name="ffoot" stiffness="60" range="-0.5 0.5" damping="1.5" axis="0 1 0"/>
            <geom name="ffoot" size="0.046 0.05550163398106905" pos="0.035679621844972954 0 -0.05550163398106905" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="667.3589674093213"/>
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
