<?xml version='1.0' encoding='utf-8'?>
<root>
  <tabbed_widget name="Main Window" parent="main_window">
    <Tab containers="1" tab_name="flutter_ros">
      <Container>
        <DockSplitter orientation="-" count="6" sizes="0.166667;0.166667;0.166667;0.166667;0.166667;0.166667">
          <DockArea name="fin rotation beta [rad]">
            <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
              <curve name="/fin/joint_states/beta/position" color="#1f77b4" />
            </plot>
          </DockArea>
          <DockArea name="body pitch alpha [rad]">
            <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
              <curve name="/fin/joint_states/alpha/position" color="#1f77b4" />
            </plot>
          </DockArea>
          <DockArea name="hinge moment [N m]">
            <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
              <curve name="/fin/hinge_moment/wrench/torque/y" color="#1f77b4" />
            </plot>
          </DockArea>
          <DockArea name="beta phase portrait: beta rate [rad/s] vs beta [rad]">
            <plot mode="XYPlot" style="Lines" flip_x="false" flip_y="false">
              <curve name="/fin/joint_states/beta/velocity" color="#1f77b4" curve_x="/fin/joint_states/beta/position" curve_y="/fin/joint_states/beta/velocity" />
            </plot>
          </DockArea>
          <DockArea name="flight speed U [m/s]">
            <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
              <curve name="/fin/flight_condition/vector/x" color="#1f77b4" />
            </plot>
          </DockArea>
          <DockArea name="V = U/(omega0 L) [-], actuator offset [rad]">
            <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
              <curve name="/fin/flight_condition/vector/y" color="#1f77b4" />
              <curve name="/fin/flight_condition/vector/z" color="#d62728" />
            </plot>
          </DockArea>
        </DockSplitter>
      </Container>
    </Tab>
    <currentTabIndex index="0" />
  </tabbed_widget>
  <use_relative_time_offset enabled="1" />
  <Plugins>
    <plugin ID="ROS2 Topic Subscriber">
      <use_header_stamp value="true" />
      <discard_large_arrays value="true" />
      <max_array_size value="100" />
      <boolean_strings_to_number value="true" />
      <remove_suffix_from_strings value="true" />
      <selected_topics value="/fin/joint_states;/fin/hinge_moment;/fin/flight_condition" />
    </plugin>
  </Plugins>
  <previouslyLoaded_Streamer name="ROS2 Topic Subscriber" />
</root>
