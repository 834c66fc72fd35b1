<?xml version="1.0"?>
<!--
  Universal Robots UR5e: plain URDF (no xacro, no meshes) of the chain base_link -> tool0.

  Source: Universal Robots' ROS 2 robot description,
    https://github.com/UniversalRobots/Universal_Robots_ROS2_Description
    branch rolling, commit 2221ec0f720fb1af99339eb891639b499b62f1da (tag 2.4.5, 2024-10-14;
    the last commit touching the files below is 352a35c19d992973db85b1289ee1747d8ebde148,
    2024-09-25), files
      urdf/ur.urdf.xacro, urdf/ur_macro.xacro, urdf/inc/ur_common.xacro   (the macros)
      config/ur5e/default_kinematics.yaml   (joint origins xyz/rpy)
      config/ur5e/physical_parameters.yaml  (masses, centres of mass, inertia rotations and
                                             tensors; the vendor notes the masses and centres
                                             of mass follow UR's article "DH parameters for
                                             calculations of kinematics and dynamics", the
                                             tensors are a cylinder approximation, and
                                             base_mass "might be incorrect": it is fixed to the
                                             base and does not enter M or G)
      config/ur5e/joint_limits.yaml         (effort, velocity, position limits; !degrees
                                             converted to radians by xacro)
  License of those files: BSD-3-Clause (package.xml; LICENSE text reproduced at the end of this
  comment). The meshes (not used here) are under their own licenses.

  How this file was made: the xacro was expanded with the real xacro, not by hand:
  xacro 2.1.1 from PyPI, installed in a throwaway virtualenv in /tmp, run as
    xacro urdf/ur.urdf.xacro ur_type:=ur5e name:=ur5e
  on a checkout of the commit above, with "$(find ur_description)" replaced by the checkout's
  path (there is no ROS here). A small script then kept only the chain base_link -> tool0 and
  copied every attribute value verbatim from xacro's output (numbers exactly as xacro printed
  them). Removed from xacro's output: every <visual> and <collision> (so nothing refers to
  package:// files), the link "world" and the fixed joint world -> base_link (identity), the two
  massless side frames "base" (base_link, rz = pi) and "ft_frame" (wrist_3_link, rx = pi), and the
  vendor's comments. Nothing else was changed.

  What the file uses (for a URDF reader):
  - fixed joints inside the chain: base_link -> base_link_inertia (rpy 0 0 pi), and
    wrist_3_link -> flange -> tool0; base_link, flange and tool0 have no <inertial>;
    base_link_inertia has mass but is rigidly fixed to base_link (no effect on M, C, G);
  - joint origins with rpy that are not exact multiples of pi/2: 1.570796327 (pi/2 + 3.2e-10),
    wrist_3 rpy = (1.570796326589793, pi, pi), and z offsets of -2.04e-11 m (all from the
    vendor's default_kinematics.yaml);
  - rotated inertial frames: upper_arm_link and forearm_link have <inertial><origin rpy="0
    1.570796326794897 0">, i.e. the tensor is given in axes rotated by that rpy about the COM;
  - every joint axis is 0 0 1 (the joint frames carry the rotations); all six joints revolute
    with effort limits 150, 150, 150, 28, 28, 28 N m; dynamics damping/friction are 0.

  LICENSE (Universal_Robots_ROS2_Description):

  Redistribution and use in source and binary forms, with or without
  modification, are permitted provided that the following conditions are met:

     * Redistributions of source code must retain the above copyright
       notice, this list of conditions and the following disclaimer.

     * Redistributions in binary form must reproduce the above copyright
       notice, this list of conditions and the following disclaimer in the
       documentation and/or other materials provided with the distribution.

     * Neither the name of the copyright holder nor the names of its
       contributors may be used to endorse or promote products derived from
       this software without specific prior written permission.

  THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS"
  AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE
  IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE
  ARE DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR CONTRIBUTORS BE
  LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR
  CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF
  SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS
  INTERRUPTION) HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN
  CONTRACT, STRICT LIABILITY, OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE)
  ARISING IN ANY WAY OUT OF THE USE OF THIS SOFTWARE, EVEN IF ADVISED OF THE
  POSSIBILITY OF SUCH DAMAGE.
-->
<robot name="ur5e">
  <link name="base_link"/>
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="base_link_inertia">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.00443333156" ixy="0.0" ixz="0.0" iyy="0.00443333156" iyz="0.0" izz="0.0072"/>
    </inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1625" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0.0 -0.00193 -0.02561" rpy="0 0 0"/>
      <mass value="3.761"/>
      <inertia ixx="0.010267499999999999" ixy="0" ixz="0" iyy="0.010267499999999999" iyz="0" izz="0.00666"/>
    </inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0.0 0.11336" rpy="0 1.570796326794897 0"/>
      <mass value="8.058"/>
      <inertia ixx="0.13388583541666665" ixy="0" ixz="0" iyy="0.13388583541666665" iyz="0" izz="0.0151074"/>
    </inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.2422 0.0 0.0265" rpy="0 1.570796326794897 0"/>
      <mass value="2.846"/>
      <inertia ixx="0.03120936758333333" ixy="0" ixz="0" iyy="0.03120936758333333" iyz="0" izz="0.004095"/>
    </inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0.1333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0.0 -0.01634 -0.0018" rpy="0 0 0"/>
      <mass value="1.37"/>
      <inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.0997 -2.044881182297852e-11" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0.0 0.01634 -0.0018" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.0025599" ixy="0" ixz="0" iyy="0.0025599" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0996 -2.042830148012698e-11" rpy="1.570796326589793 3.141592653589793 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.001159" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="9.890414008333333e-05" ixy="0" ixz="0" iyy="9.890414008333333e-05" iyz="0" izz="0.0001321171875"/>
    </inertial>
  </link>
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/>
  </joint>
  <link name="flange"/>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/>
  </joint>
  <link name="tool0"/>
</robot>
