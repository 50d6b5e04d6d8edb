<mujoco model="hpam_arm_4">
  <compiler angle="radian"/>

  <option timestep="0.0001">
    <flag energy="enable"/>
  </option>

  <worldbody>
    <geom name="mount" size="0.1 0.1 0.005" pos="0 0 0.0075" type="box" contype="0" conaffinity="0"/>
    <camera name="side" quat="0.67082 0.67082 0.223607 0.223607" pos="0.50025 -0.567 -0.089"/>
    <light pos="0.3 -0.3 0.5" dir="-0.408248 0.408248 -0.816497"/>
    <body name="plate0" quat="0 1 0 0">
      <geom name="plate0" size="0.065 0.0025" type="cylinder" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1" mass="0.04"/>
      <site name="plate0_out0" pos="0.04 0 0.0025"/>
      <site name="plate0_out1" pos="-0.02 0.034641 0.0025"/>
      <site name="plate0_out2" pos="-0.02 -0.034641 0.0025"/>
      <body name="plate1" pos="0 0 0.055">
        <joint name="seg0_z" type="slide" stiffness="20000" springref="0.0005" damping="40"/>
        <joint name="seg0_rx" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="1 0 0"/>
        <joint name="seg0_ry" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="0 1 0"/>
        <geom name="plate1" size="0.065 0.0025" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.04"/>
        <site name="plate1_in0" pos="0.04 0 -0.0025"/>
        <site name="plate1_out0" pos="0.04 0 0.0025"/>
        <site name="plate1_in1" pos="-0.02 0.034641 -0.0025"/>
        <site name="plate1_out1" pos="-0.02 0.034641 0.0025"/>
        <site name="plate1_in2" pos="-0.02 -0.034641 -0.0025"/>
        <site name="plate1_out2" pos="-0.02 -0.034641 0.0025"/>
        <body name="plate2" pos="0 0 0.055">
          <joint name="seg1_z" type="slide" stiffness="20000" springref="0.0005" damping="40"/>
          <joint name="seg1_rx" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="1 0 0"/>
          <joint name="seg1_ry" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="0 1 0"/>
          <geom name="plate2" size="0.065 0.0025" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.04"/>
          <site name="plate2_in0" pos="0.04 0 -0.0025"/>
          <site name="plate2_out0" pos="0.04 0 0.0025"/>
          <site name="plate2_in1" pos="-0.02 0.034641 -0.0025"/>
          <site name="plate2_out1" pos="-0.02 0.034641 0.0025"/>
          <site name="plate2_in2" pos="-0.02 -0.034641 -0.0025"/>
          <site name="plate2_out2" pos="-0.02 -0.034641 0.0025"/>
          <body name="plate3" pos="0 0 0.055">
            <joint name="seg2_z" type="slide" stiffness="20000" springref="0.0005" damping="40"/>
            <joint name="seg2_rx" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="1 0 0"/>
            <joint name="seg2_ry" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="0 1 0"/>
            <geom name="plate3" size="0.065 0.0025" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.04"/>
            <site name="plate3_in0" pos="0.04 0 -0.0025"/>
            <site name="plate3_out0" pos="0.04 0 0.0025"/>
            <site name="plate3_in1" pos="-0.02 0.034641 -0.0025"/>
            <site name="plate3_out1" pos="-0.02 0.034641 0.0025"/>
            <site name="plate3_in2" pos="-0.02 -0.034641 -0.0025"/>
            <site name="plate3_out2" pos="-0.02 -0.034641 0.0025"/>
            <body name="plate4" pos="0 0 0.055">
              <joint name="seg3_z" type="slide" stiffness="20000" springref="0.0005" damping="40"/>
              <joint name="seg3_rx" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="1 0 0"/>
              <joint name="seg3_ry" stiffness="0.5" damping="0.2" pos="0 0 -0.0275" axis="0 1 0"/>
              <geom name="plate4" size="0.065 0.0025" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.04"/>
              <site name="plate4_in0" pos="0.04 0 -0.0025"/>
              <site name="plate4_in1" pos="-0.02 0.034641 -0.0025"/>
              <site name="plate4_in2" pos="-0.02 -0.034641 -0.0025"/>
              <site name="tip" size="0.004" pos="0 0 0.0025" rgba="1 0.1 0.1 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="muscle0_0" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate0_out0"/>
      <site site="plate1_in0"/>
    </spatial>
    <spatial name="muscle0_1" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate0_out1"/>
      <site site="plate1_in1"/>
    </spatial>
    <spatial name="muscle0_2" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate0_out2"/>
      <site site="plate1_in2"/>
    </spatial>
    <spatial name="muscle1_0" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate1_out0"/>
      <site site="plate2_in0"/>
    </spatial>
    <spatial name="muscle1_1" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate1_out1"/>
      <site site="plate2_in1"/>
    </spatial>
    <spatial name="muscle1_2" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate1_out2"/>
      <site site="plate2_in2"/>
    </spatial>
    <spatial name="muscle2_0" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate2_out0"/>
      <site site="plate3_in0"/>
    </spatial>
    <spatial name="muscle2_1" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate2_out1"/>
      <site site="plate3_in1"/>
    </spatial>
    <spatial name="muscle2_2" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate2_out2"/>
      <site site="plate3_in2"/>
    </spatial>
    <spatial name="muscle3_0" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate3_out0"/>
      <site site="plate4_in0"/>
    </spatial>
    <spatial name="muscle3_1" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate3_out1"/>
      <site site="plate4_in1"/>
    </spatial>
    <spatial name="muscle3_2" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.015" rgba="0.9 0.5 0.2 0.6" springlength="0.0505">
      <site site="plate3_out2"/>
      <site site="plate4_in2"/>
    </spatial>
  </tendon>

  <actuator>
    <general name="muscle0_0" tendon="muscle0_0" ctrllimited="false"/>
    <general name="muscle0_1" tendon="muscle0_1" ctrllimited="false"/>
    <general name="muscle0_2" tendon="muscle0_2" ctrllimited="false"/>
    <general name="muscle1_0" tendon="muscle1_0" ctrllimited="false"/>
    <general name="muscle1_1" tendon="muscle1_1" ctrllimited="false"/>
    <general name="muscle1_2" tendon="muscle1_2" ctrllimited="false"/>
    <general name="muscle2_0" tendon="muscle2_0" ctrllimited="false"/>
    <general name="muscle2_1" tendon="muscle2_1" ctrllimited="false"/>
    <general name="muscle2_2" tendon="muscle2_2" ctrllimited="false"/>
    <general name="muscle3_0" tendon="muscle3_0" ctrllimited="false"/>
    <general name="muscle3_1" tendon="muscle3_1" ctrllimited="false"/>
    <general name="muscle3_2" tendon="muscle3_2" ctrllimited="false"/>
  </actuator>
</mujoco>
