<?xml version="1.0"?>
<!--
  The messages groundnav and vehicle-sim speak that the installed pymavlink's
  common dialect lacks. Fields, types and order exactly as in MAVLink's
  common.xml (the CRC extra depends on them: COMPONENT_METADATA's is 182, as PX4,
  QGroundControl and MAVSDK compute it). groundnav_v20.py is pymavlink's mavgen
  output for this file: regenerate with `python mavlink_dialect/generate.py`
  (tests/mavlink/test_dialect.py fails when the two differ).
-->
<mavlink>
  <version>3</version>
  <dialect>0</dialect>
  <messages>
    <message id="397" name="COMPONENT_METADATA">
      <description>Component metadata message, which may be requested using MAV_CMD_REQUEST_MESSAGE: the MAVLink FTP URI and CRC32 of the component's general metadata file, which lists the other metadata files (COMP_METADATA_TYPE).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since system boot).</field>
      <field type="uint32_t" name="file_crc">CRC32 of the general metadata file.</field>
      <field type="char[100]" name="uri">MAVLink FTP URI for the general metadata file (COMP_METADATA_TYPE_GENERAL), which may be compressed with xz. The string needs to be zero terminated.</field>
    </message>
  </messages>
</mavlink>
