rosbag2_bagfile_information:
  version: 8
  storage_identifier: mcap
  relative_file_paths: [tiny_none.mcap, tiny.db3, gone_0.mcap]
  compression_format: zstd
  compression_mode: FILE
