<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="large_buffers" is_default_profile="true">
      <rtps>
        <builtinTransports sockets_size="4194304">DEFAULT</builtinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
