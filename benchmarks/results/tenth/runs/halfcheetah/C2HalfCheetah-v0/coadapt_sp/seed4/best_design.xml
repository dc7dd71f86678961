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
    <geom name="floor" size="40 40 40" type="plane" conaffinity="1" rgba="0.8 0.9 0.8 1" density="562.5050156994964" material="MatPlane"/>
    <light pos="0 0 1.3" dir="-0 0 -1.3" cutoff="100" exponent="1" diffuse="1 1 1" specular="0.1 0.1 0.1" type="directional"/>
    <body name="torso" pos="0 0 0.968010155361529">
      <joint name="rootx" type="slide" stiffness="0" armature="0" damping="0" axis="1 0 0" limited="false"/>
      <joint name="rootz" type="slide" stiffness="0" armature="0" damping="0" limited="false"/>
      <joint name="rooty" stiffness="0" armature="0" damping="0" axis="0 1 0" limited="false"/>
      <geom name="torso" size="0.046" fromto="-0.5 0 0 0.5 0 0" type="capsule" density="562.5050156994964"/>
      <geom name="head" size="0.046 0.15" pos="0.6 0 0.1" axisangle="0 1 0 0.87" type="capsule" density="562.5050156994964"/>
      <camera name="track" xyaxes="1 0 0 0 0 1" pos="0 -3 0.3" mode="trackcom"/>
      <body name="bthigh" pos="-0.5 0 0">
        <joint name="bthigh" stiffness="240" range="-0.52 1.05" damping="6" axis="0 1 0"/>
        <geom name="bthigh" size="0.046 0.21418536204543767" pos="0.14771404278995703 0 -0.19202825562694414" axisangle="0 1 0 -3.8" type="capsule" density="562.5050156994964"/>
        <body name="bshin" pos="0.23634246846393125 0 -0.3692851069748926">
          <joint name="bshin" stiffness="180" range="-0.785 0.785" damping="4.5" axis="0 1 0"/>
          <geom name="bshin" size="0.046 0.21074023059414146" pos="-0.19669088188786538 0 -0.09834544094393269" axisangle="0 1 0 -2.03" type="capsule" rgba="0.9 0.6 0.6 1" density="562.5050156994964"/>
          <body name="bfoot" pos="-0.39338176377573075 0 -0.19669088188786538">
            <joint name="bfoot" stiffness="120" range="-0.4 0.785" damping="3" axis="0 1 0"/>
            <geom name="bfoot" size="0.046 0.14011656151520685" pos="0.04471805154740644 0 -0.1445883666699475" axisangle="0 1 0 -0.27" type="capsule" rgba="0.9 0.6 0.6 1" density="562.5050156994964"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos="0.5 0 0">
        <joint name="fthigh" stiffness="180" range="-1 0.7" damping="4.5" axis="0 1 0"/>
        <geom name="fthigh" size="0.046 0.19405215033346254" pos="-0.1021327107018224 0 -0.1750846469174098" axisangle="0 1 0 0.52" type="capsule" density="562.5050156994964"/>
        <body name="fshin" pos="-0.2042654214036448 0 -0.3501692938348196">
          <joint name="fshin" stiffness="120" range="-1.2 0.87" damping="3" axis="0 1 0"/>
          <geom name="fshin" size="0.046 0.14104537820971166" pos="0.08649009041161565 0 -0.11975550980069857" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="562.5050156994964"/>
          <body name="ffoot" pos="0.1729801808232313 0 -0.23951101960139715">
            <joint name="ffoot" stiffness="60" range="-0.5 0.5" damping="1.5" axis="0 1 0"/>
            <geom name="ffoot" size="0.046 0.07652810585615598" pos="0.04919663947895741 0 -0.07652810585615598" axisangle="0 1 0 -0.6" type="capsule" rgba="0.9 0.6 0.6 1" density="562.5050156994964"/>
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
