rosbag2_bagfile_information:
  version: 5
  storage_identifier: mcap
  relative_file_paths:
    - tiny_none.mcap
  compression_format: ""
  compression_mode: ""
