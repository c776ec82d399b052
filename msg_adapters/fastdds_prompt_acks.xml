<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of a process that waits for its commands to be acknowledged (the test
     kit, our tests): a reliable writer asks for acknowledgements with its heartbeat, every
     3 s by default, so wait_for_all_acked after the first message took 3 s. Every 5 ms it
     takes about a millisecond. Load it with FASTRTPS_DEFAULT_PROFILES_FILE before the
     process creates its first participant. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="clutch_sim_prompt_acks" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>5000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
