<mujoco model="hpam_worm_6">
  <compiler angle="radian"/>

  <option timestep="0.0001">
    <flag energy="enable"/>
  </option>

  <worldbody>
    <camera name="side" quat="0.797103 0.603844 0 0" pos="0.164 -0.9 0.25"/>
    <light pos="0.1 0 0.6"/>
    <body name="pipe0" pos="0.314 0 0">
      <geom name="wall0_0" size="0.614 0.0015 0.0110385" pos="0 0.0315 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_1" size="0.614 0.0015 0.0110385" pos="0 0.0272798 0.01575" quat="0.965926 0.258819 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_2" size="0.614 0.0015 0.0110385" pos="0 0.01575 0.0272798" quat="0.866025 0.5 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_3" size="0.614 0.0015 0.0110385" pos="0 0 0.0315" quat="0.707107 0.707107 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_4" size="0.614 0.0015 0.0110385" pos="0 -0.01575 0.0272798" quat="0.5 0.866025 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_5" size="0.614 0.0015 0.0110385" pos="0 -0.0272798 0.01575" quat="0.258819 0.965926 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_6" size="0.614 0.0015 0.0110385" pos="0 -0.0315 0" quat="0 1 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_7" size="0.614 0.0015 0.0110385" pos="0 -0.0272798 -0.01575" quat="-0.258819 0.965926 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_8" size="0.614 0.0015 0.0110385" pos="0 -0.01575 -0.0272798" quat="-0.5 0.866025 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_9" size="0.614 0.0015 0.0110385" pos="0 0 -0.0315" quat="-0.707107 0.707107 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_10" size="0.614 0.0015 0.0110385" pos="0 0.01575 -0.0272798" quat="-0.866025 0.5 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
      <geom name="wall0_11" size="0.614 0.0015 0.0110385" pos="0 0.0272798 -0.01575" quat="-0.965926 0.258819 0 0" type="box" contype="0" conaffinity="2" group="1" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.7 0.7 0.75 0.25"/>
    </body>
    <body name="lid0">
      <joint name="lid0_x" type="slide" axis="1 0 0"/>
      <geom name="lid0" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
      <site name="lid0_rear" pos="-0.002 0 0"/>
      <site name="lid0_front" pos="0.002 0 0"/>
      <body name="waist0" pos="0.027 0 0">
        <joint name="waist0_x" type="slide" axis="1 0 0"/>
        <geom name="muscle0" size="0.025 0.0225 0.0225" type="ellipsoid" contype="0" conaffinity="0" rgba="0.9 0.5 0.2 0.35" mass="0.005"/>
        <body name="pad0_0">
          <joint name="pad0_0" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 1 0"/>
          <geom name="pad0_0" size="0.004" pos="0 0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
        </body>
        <body name="pad0_1">
          <joint name="pad0_1" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5"/>
          <geom name="pad0_1" size="0.004" pos="0 0 0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
        </body>
        <body name="pad0_2">
          <joint name="pad0_2" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 -1 0"/>
          <geom name="pad0_2" size="0.004" pos="0 -0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
        </body>
        <body name="pad0_3">
          <joint name="pad0_3" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 0 -1"/>
          <geom name="pad0_3" size="0.004" pos="0 0 -0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
        </body>
      </body>
      <body name="lid1" pos="0.054 0 0">
        <joint name="lid1_x" type="slide" stiffness="5000" springref="0.001" damping="5" axis="1 0 0"/>
        <geom name="lid1" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
        <site name="lid1_rear" pos="-0.002 0 0"/>
        <site name="lid1_front" pos="0.002 0 0"/>
        <body name="waist1" pos="0.027 0 0">
          <joint name="waist1_x" type="slide" axis="1 0 0"/>
          <geom name="muscle1" size="0.025 0.0225 0.0225" type="ellipsoid" contype="0" conaffinity="0" rgba="0.9 0.5 0.2 0.35" mass="0.005"/>
          <body name="pad1_0">
            <joint name="pad1_0" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 1 0"/>
            <geom name="pad1_0" size="0.004" pos="0 0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
          </body>
          <body name="pad1_1">
            <joint name="pad1_1" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5"/>
            <geom name="pad1_1" size="0.004" pos="0 0 0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
          </body>
          <body name="pad1_2">
            <joint name="pad1_2" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 -1 0"/>
            <geom name="pad1_2" size="0.004" pos="0 -0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
          </body>
          <body name="pad1_3">
            <joint name="pad1_3" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 0 -1"/>
            <geom name="pad1_3" size="0.004" pos="0 0 -0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
          </body>
        </body>
        <body name="lid2" pos="0.054 0 0">
          <joint name="lid2_x" type="slide" stiffness="5000" springref="0.001" damping="5" axis="1 0 0"/>
          <geom name="lid2" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
          <site name="lid2_rear" pos="-0.002 0 0"/>
          <site name="lid2_front" pos="0.002 0 0"/>
          <body name="waist2" pos="0.027 0 0">
            <joint name="waist2_x" type="slide" axis="1 0 0"/>
            <geom name="muscle2" size="0.025 0.0225 0.0225" type="ellipsoid" contype="0" conaffinity="0" rgba="0.9 0.5 0.2 0.35" mass="0.005"/>
            <body name="pad2_0">
              <joint name="pad2_0" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 1 0"/>
              <geom name="pad2_0" size="0.004" pos="0 0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
            </body>
            <body name="pad2_1">
              <joint name="pad2_1" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5"/>
              <geom name="pad2_1" size="0.004" pos="0 0 0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
            </body>
            <body name="pad2_2">
              <joint name="pad2_2" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 -1 0"/>
              <geom name="pad2_2" size="0.004" pos="0 -0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
            </body>
            <body name="pad2_3">
              <joint name="pad2_3" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 0 -1"/>
              <geom name="pad2_3" size="0.004" pos="0 0 -0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
            </body>
          </body>
          <body name="lid3" pos="0.054 0 0">
            <joint name="lid3_x" type="slide" stiffness="5000" springref="0.001" damping="5" axis="1 0 0"/>
            <geom name="lid3" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
            <site name="lid3_rear" pos="-0.002 0 0"/>
            <site name="lid3_front" pos="0.002 0 0"/>
            <body name="waist3" pos="0.027 0 0">
              <joint name="waist3_x" type="slide" axis="1 0 0"/>
              <geom name="muscle3" size="0.025 0.0225 0.0225" type="ellipsoid" contype="0" conaffinity="0" rgba="0.9 0.5 0.2 0.35" mass="0.005"/>
              <body name="pad3_0">
                <joint name="pad3_0" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 1 0"/>
                <geom name="pad3_0" size="0.004" pos="0 0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
              </body>
              <body name="pad3_1">
                <joint name="pad3_1" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5"/>
                <geom name="pad3_1" size="0.004" pos="0 0 0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
              </body>
              <body name="pad3_2">
                <joint name="pad3_2" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 -1 0"/>
                <geom name="pad3_2" size="0.004" pos="0 -0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
              </body>
              <body name="pad3_3">
                <joint name="pad3_3" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 0 -1"/>
                <geom name="pad3_3" size="0.004" pos="0 0 -0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
              </body>
            </body>
            <body name="lid4" pos="0.054 0 0">
              <joint name="lid4_x" type="slide" stiffness="5000" springref="0.001" damping="5" axis="1 0 0"/>
              <geom name="lid4" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
              <site name="lid4_rear" pos="-0.002 0 0"/>
              <site name="lid4_front" pos="0.002 0 0"/>
              <body name="waist4" pos="0.027 0 0">
                <joint name="waist4_x" type="slide" axis="1 0 0"/>
                <geom name="muscle4" size="0.025 0.0225 0.0225" type="ellipsoid" contype="0" conaffinity="0" rgba="0.9 0.5 0.2 0.35" mass="0.005"/>
                <body name="pad4_0">
                  <joint name="pad4_0" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 1 0"/>
                  <geom name="pad4_0" size="0.004" pos="0 0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                </body>
                <body name="pad4_1">
                  <joint name="pad4_1" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5"/>
                  <geom name="pad4_1" size="0.004" pos="0 0 0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                </body>
                <body name="pad4_2">
                  <joint name="pad4_2" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 -1 0"/>
                  <geom name="pad4_2" size="0.004" pos="0 -0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                </body>
                <body name="pad4_3">
                  <joint name="pad4_3" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 0 -1"/>
                  <geom name="pad4_3" size="0.004" pos="0 0 -0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                </body>
              </body>
              <body name="lid5" pos="0.054 0 0">
                <joint name="lid5_x" type="slide" stiffness="5000" springref="0.001" damping="5" axis="1 0 0"/>
                <geom name="lid5" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
                <site name="lid5_rear" pos="-0.002 0 0"/>
                <site name="lid5_front" pos="0.002 0 0"/>
                <body name="waist5" pos="0.027 0 0">
                  <joint name="waist5_x" type="slide" axis="1 0 0"/>
                  <geom name="muscle5" size="0.025 0.0225 0.0225" type="ellipsoid" contype="0" conaffinity="0" rgba="0.9 0.5 0.2 0.35" mass="0.005"/>
                  <body name="pad5_0">
                    <joint name="pad5_0" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 1 0"/>
                    <geom name="pad5_0" size="0.004" pos="0 0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                  </body>
                  <body name="pad5_1">
                    <joint name="pad5_1" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5"/>
                    <geom name="pad5_1" size="0.004" pos="0 0 0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                  </body>
                  <body name="pad5_2">
                    <joint name="pad5_2" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 -1 0"/>
                    <geom name="pad5_2" size="0.004" pos="0 -0.021 0" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                  </body>
                  <body name="pad5_3">
                    <joint name="pad5_3" type="slide" solreflimit="0.0002" range="-0.002 0.007" damping="1.5" axis="0 0 -1"/>
                    <geom name="pad5_3" size="0.004" pos="0 0 -0.021" contype="2" conaffinity="0" friction="0.6" solref="0.0002" solimp="0.99 0.999 0.0001" rgba="0.1 0.7 0.3 1" mass="0.00125"/>
                  </body>
                </body>
                <body name="lid6" pos="0.054 0 0">
                  <joint name="lid6_x" type="slide" stiffness="5000" springref="0.001" damping="5" axis="1 0 0"/>
                  <geom name="lid6" size="0.025 0.002" quat="0.707107 0 0.707107 0" type="cylinder" contype="0" conaffinity="0" rgba="0.2 0.4 0.8 1" mass="0.01"/>
                  <site name="lid6_rear" pos="-0.002 0 0"/>
                  <site name="lid6_front" pos="0.002 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="muscle0" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.002" rgba="0.9 0.3 0.1 1" springlength="0.051">
      <site site="lid0_front"/>
      <site site="lid1_rear"/>
    </spatial>
    <spatial name="muscle1" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.002" rgba="0.9 0.3 0.1 1" springlength="0.051">
      <site site="lid1_front"/>
      <site site="lid2_rear"/>
    </spatial>
    <spatial name="muscle2" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.002" rgba="0.9 0.3 0.1 1" springlength="0.051">
      <site site="lid2_front"/>
      <site site="lid3_rear"/>
    </spatial>
    <spatial name="muscle3" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.002" rgba="0.9 0.3 0.1 1" springlength="0.051">
      <site site="lid3_front"/>
      <site site="lid4_rear"/>
    </spatial>
    <spatial name="muscle4" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.002" rgba="0.9 0.3 0.1 1" springlength="0.051">
      <site site="lid4_front"/>
      <site site="lid5_rear"/>
    </spatial>
    <spatial name="muscle5" limited="true" range="0 0.05" solreflimit="0.0002" solimplimit="0.99 0.999 0.0001" width="0.002" rgba="0.9 0.3 0.1 1" springlength="0.051">
      <site site="lid5_front"/>
      <site site="lid6_rear"/>
    </spatial>
  </tendon>

  <equality>
    <joint name="waist0" joint1="waist0_x" joint2="lid1_x" polycoef="0 0.5 0 0 0" solref="0.0002" solimp="0.99 0.999 0.0001"/>
    <joint name="waist1" joint1="waist1_x" joint2="lid2_x" polycoef="0 0.5 0 0 0" solref="0.0002" solimp="0.99 0.999 0.0001"/>
    <joint name="waist2" joint1="waist2_x" joint2="lid3_x" polycoef="0 0.5 0 0 0" solref="0.0002" solimp="0.99 0.999 0.0001"/>
    <joint name="waist3" joint1="waist3_x" joint2="lid4_x" polycoef="0 0.5 0 0 0" solref="0.0002" solimp="0.99 0.999 0.0001"/>
    <joint name="waist4" joint1="waist4_x" joint2="lid5_x" polycoef="0 0.5 0 0 0" solref="0.0002" solimp="0.99 0.999 0.0001"/>
    <joint name="waist5" joint1="waist5_x" joint2="lid6_x" polycoef="0 0.5 0 0 0" solref="0.0002" solimp="0.99 0.999 0.0001"/>
  </equality>

  <actuator>
    <general name="muscle0" tendon="muscle0" ctrllimited="false"/>
    <general name="pad0_0" joint="pad0_0" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad0_1" joint="pad0_1" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad0_2" joint="pad0_2" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad0_3" joint="pad0_3" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="muscle1" tendon="muscle1" ctrllimited="false"/>
    <general name="pad1_0" joint="pad1_0" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad1_1" joint="pad1_1" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad1_2" joint="pad1_2" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad1_3" joint="pad1_3" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="muscle2" tendon="muscle2" ctrllimited="false"/>
    <general name="pad2_0" joint="pad2_0" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad2_1" joint="pad2_1" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad2_2" joint="pad2_2" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad2_3" joint="pad2_3" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="muscle3" tendon="muscle3" ctrllimited="false"/>
    <general name="pad3_0" joint="pad3_0" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad3_1" joint="pad3_1" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad3_2" joint="pad3_2" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad3_3" joint="pad3_3" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="muscle4" tendon="muscle4" ctrllimited="false"/>
    <general name="pad4_0" joint="pad4_0" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad4_1" joint="pad4_1" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad4_2" joint="pad4_2" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad4_3" joint="pad4_3" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="muscle5" tendon="muscle5" ctrllimited="false"/>
    <general name="pad5_0" joint="pad5_0" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad5_1" joint="pad5_1" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad5_2" joint="pad5_2" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
    <general name="pad5_3" joint="pad5_3" ctrllimited="false" biastype="affine" gainprm="300" biasprm="0 -300"/>
  </actuator>
</mujoco>
