rosbag2_bagfile_information:
  version: 5
  storage_identifier: sqlite3
  relative_file_paths:
    - tiny.db3
  compression_format: ""
  compression_mode: ""
  duration:
    nanoseconds: 1000
  starting_time:
    nanoseconds_since_epoch: 1000
  message_count: 2
  topics_with_message_count:
    - topic_metadata:
        name: /camera/camera_info
        type: sensor_msgs/msg/CameraInfo
        serialization_format: cdr
        offered_qos_profiles: ""
      message_count: 1
