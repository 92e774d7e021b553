#pragma once
// The outputs every command writes are the jobs library's (enclose/jobs/output_files.hpp);
// the CLI's code names them as its own.
#include "enclose/jobs/output_files.hpp"

namespace enclose::tools {

using jobs::check_video_written;
using jobs::clear_outputs;
using jobs::FolderLock;
using jobs::make_output_dir;
using jobs::open_mp4v_writer;
using jobs::OutputError;
using jobs::read_text_file;
using jobs::RowFile;
using jobs::stop_flag;
using jobs::StopSignals;
using jobs::write_error;
using jobs::write_text;

}  // namespace enclose::tools
