<?xml version='1.0' encoding='UTF-8'?>
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab tab_name="clutch" containers="1">
   <Container>
    <DockSplitter orientation="-" count="5" sizes="0.200000;0.200000;0.200000;0.200000;0.200000">
     <DockArea name="speeds and slip (rad/s)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/clutch/joint_states/base_shaft/velocity" />
       <curve name="/clutch/joint_states/follower_shaft/velocity" />
       <curve name="/clutch/slip/data" />
      </plot>
     </DockArea>
     <DockArea name="applied normal force (N)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/clutch/applied_normal_force/data" />
      </plot>
     </DockArea>
     <DockArea name="clutch torque (N m)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/clutch/clutch_torque/data" />
      </plot>
     </DockArea>
     <DockArea name="temperature (°C)">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/clutch/temperature/temperature" />
      </plot>
     </DockArea>
     <DockArea name="state">
      <plot mode="TimeSeries" style="Lines" flip_x="false" flip_y="false">
       <range left="0" right="1" bottom="0" top="1" />
       <limitY />
       <curve name="/clutch/locked/data" />
       <curve name="/clutch/engaged/data" />
       <curve name="/clutch/faulted/data" />
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0" />
 </tabbed_widget>
 <use_relative_time_offset enabled="1" />
</root>
