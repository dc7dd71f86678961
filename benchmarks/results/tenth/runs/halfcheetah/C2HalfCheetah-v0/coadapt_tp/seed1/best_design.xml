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
    <geom name="floor" size="40 40 40" type="plane" conaffinity="1" rgba="0.8 0.9 0.8 1" density="605.2246196731943" material="MatPlane"/>
    <light pos="0 0 1.3" dir="-0 0 -1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional"/>
    <body name="torso" pos="0 0 0.8817839025874277">
      <joint name="rootx" type="slide" stiffness="0" armature="0" damping="0" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" stiffness="0" armature="0" damping="0" limited="false"/>
      <joint name="rooty" stiffness="0" armature="0" damping="0" axis="0 1 0" limited="false"/>
      <geom name="torso" size="0.046" fromto="-0.5 0 0 0.5 0 0" type="capsule" density="605.2246196731943"/>
      <geom name="head" size="0.046 0.15" pos="0.6 0 0.1" axisangle="0 1 0 0.87" type="capsule" density="605.2246196731943"/>
      <camera name="track" xyaxes="1 0 0 0 0 1" pos="0 -3 0.3" mode="trackcom"/>
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" stiffness="240" range="-0.52 1.05" damping="6" axis="0 1 0"/>
        <geom name="bthigh" size="0.046 0.21660561931915778" pos="0.1493831857373502 0 -0.19419814145855527" axisangle="0 1 0 -3.8" type="capsule" density="605.2246196731943"/>
        <body name="bshin" pos="0.23901309717976035 0 -0.3734579643433755">
          <joint name="bshin" stiffness="180" range="-0.785 0.785" damping="4.5" axis="0 1 0"/>
          <geom name="bshin" size="0.046 0.11760421956377227" pos="-0.1097639382595208 0 -0.0548819691297604" axisangle="0 1 0 -2.03" type="capsule" rgba="0.9 0.6 0.6 1" density="605.2246196731943"/>
          <body name="bfoot" pos="-0.2195278765190416 0 -0.1097639382595208">
            <joint name="bfoot" stiffness="120" range="-0.4 0.785" damping="3" axis="0 1 0"/>
            <geom name="bfoot" size="0.046 0.13837672524856215" pos="0.04416278465379643 0 -0.1427930037139418" axisangle="0 1 0 -0.27" type="capsule" rgba="0.9 0.6 0.6 1" density="605.2246196731943"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" stiffness="180" range="-1 0.7" damping="4.5" axis="0 1 0"/>
        <geom name="fthigh" size="0.046 0.18896660271553234" pos="-0.09945610669238544 0 -0.17049618290123217" axisangle="0 1 0 0.52" type="capsule" density="605.2246196731943"/>
        <body name="fshin" pos="-0.1989122133847709 0 -0.34099236580246434">
          <joint name="fshin" stiffness="120" range="-1.2 0.87" damping="3" axis="0 1 0"/>
          <geom name="fshin" size="0.046 0.14507053267538" pos="0.08895834550848775 0 -0.12317309378098303" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="605.2246196731943"/>
          <body name="ffoot" pos="0.1779166910169755 0 -0.24634618756196605">
            <joint name="ffoot" stiffness="60" range="-0.5 0.5" damping="1.5" axis="0 1 0"/>
            <geom name="ffoot" size="0.046 0.03790943362305946" pos="0.024370350186252505 0 -0.03790943362305946" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="605.2246196731943"/>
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
