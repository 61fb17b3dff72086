<?xml version='1.0' encoding='UTF-8'?>
<!-- PlotJuggler layout for parachute_ros: the estimator's outputs against the synthetic truth, and the
     stability margins. Topics: msg_docs/topics.md (and msg_docs/bags.md for /truth/*). -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="estimate">
   <Container>
    <DockSplitter orientation="-" count="4" sizes="0.250000;0.250000;0.250000;0.250000">
     <DockArea name="altitude (m MSL)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/estimate/altitude" color="#1f77b4"/>
        <curve name="/truth/odometry/pose/pose/position/z" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="pitch, angle of attack (rad)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/estimate/pitch" color="#1f77b4"/>
        <curve name="/truth/pitch/vector/x" color="#d62728"/>
        <curve name="/estimate/angle_of_attack" color="#2ca02c"/>
        <curve name="/truth/angle_of_attack/vector/x" color="#ff7f0e"/>
      </plot>
     </DockArea>
     <DockArea name="descent rate, speed (m/s)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/estimate/descent_rate" color="#1f77b4"/>
        <curve name="/truth/descent_rate/vector/x" color="#d62728"/>
        <curve name="/estimate/speed" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="pitch rate (rad/s), body velocity (m/s)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/estimate/pitch_rate" color="#1f77b4"/>
        <curve name="/estimate/odometry/twist/twist/linear/x" color="#d62728"/>
        <curve name="/estimate/odometry/twist/twist/linear/z" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <Tab containers="1" tab_name="stability">
   <Container>
    <DockSplitter orientation="-" count="4" sizes="0.250000;0.250000;0.250000;0.250000">
     <DockArea name="damping ratio">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/stability/margins/damping_ratio" color="#1f77b4"/>
        <curve name="/stability/ground/margins/damping_ratio" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="period (s)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/stability/margins/period" color="#1f77b4"/>
        <curve name="/stability/ground/margins/period" color="#d62728"/>
      </plot>
     </DockArea>
     <DockArea name="real parts of the pitch roots (1/s)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/stability/margins/roots_real[0]" color="#1f77b4"/>
        <curve name="/stability/margins/roots_real[1]" color="#d62728"/>
        <curve name="/stability/margins/roots_real[2]" color="#2ca02c"/>
      </plot>
     </DockArea>
     <DockArea name="dCN/dalpha, critical, margin (1/rad)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" top="1" bottom="0"/>
       <limitY/>
        <curve name="/stability/margins/cn_alpha" color="#1f77b4"/>
        <curve name="/stability/margins/critical_cn_alpha" color="#d62728"/>
        <curve name="/stability/margins/cn_alpha_margin" color="#2ca02c"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
 <Plugins>
  <plugin ID="DataLoad MCAP"/>
  <plugin ID="ROS2 Topic Subscriber">
   <use_header_stamp value="true"/>
   <discard_large_arrays value="true"/>
   <max_array_size value="100"/>
   <boolean_strings_to_number value="true"/>
   <remove_suffix_from_strings value="true"/>
   <selected_topics value="/diagnostics;/estimate;/estimate/odometry;/stability/ground/margins;/stability/margins;/stability/report;/truth/angle_of_attack;/truth/descent_rate;/truth/odometry;/truth/pitch"/>
  </plugin>
 </Plugins>
 <previouslyLoaded_Datafiles/>
 <customMathEquations/>
 <snippets/>
</root>
