// replay_footage with several perception threads gives the measurements of one, in the
// frames' order, on footage where the target comes and goes: frames of a real recording
// with no target (Debian opencv-doc's vtest.avi, cropped to the sample clip's size), the
// sample clip, the recording again, the clip again. Frames perceived ahead of one that
// starts a track are perceived again from it (frames_perceived_again), so the threads
// cannot change what is measured; with and without the clip's camera pose (telemetry).
// The coarse tag look acquisition takes between first looks changes nothing measured either.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "enclose/io/calibration.hpp"
#include "enclose/io/frame_source.hpp"
#include "enclose/sim/replay.hpp"
#include "source_paths.hpp"

namespace fs = std::filesystem;
using namespace enclose;

namespace {

using enclose::testing::kFootageSample;
const fs::path kVtest = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";

/// The recording's frames (no target), the clip's, the recording's, the clip's again.
std::vector<perception::Frame> comes_and_goes(bool with_pose) {
  std::vector<perception::Frame> clip;
  std::unique_ptr<io::FrameSource> source =
      std::make_unique<io::VideoFileSource>((kFootageSample / "clip.mp4").string());
  if (with_pose)
    source = std::make_unique<io::WithTelemetry>(std::move(source),
                                                 io::load_telemetry((kFootageSample / "telemetry.csv").string()));
  for (perception::Frame f; source->next(f);) {
    f.image = f.image.clone();
    clip.push_back(f);
  }
  std::vector<perception::Frame> empty;
  io::VideoFileSource recording(kVtest.string());
  for (perception::Frame f; empty.size() < 40 && recording.next(f);) {
    perception::Frame e = clip.front();  // the clip's camera pose, the recording's pixels
    e.image = f.image(cv::Rect(64, 48, clip.front().image.cols, clip.front().image.rows)).clone();
    empty.push_back(e);
  }
  std::vector<perception::Frame> out;
  const double dt = clip[1].time - clip[0].time;
  for (const auto* part : {&empty, &clip, &empty, &clip})
    for (perception::Frame f : *part) {
      f.time = out.empty() ? 0.0 : out.back().time + dt;
      out.push_back(f);
    }
  return out;
}

class Collect final : public sim::ReplaySink {
 public:
  void frame(const perception::Frame&, const perception::Measurement& m, const sim::OpenLoopCommand*) override {
    measurements.push_back(m);
  }
  std::vector<perception::Measurement> measurements;
};

sim::ReplaySummary replay(const std::vector<perception::Frame>& frames, int threads, Collect& sink) {
  sim::ReplayOptions options;
  options.camera = io::load_calibration((kFootageSample / "camera.yaml").string());
  options.threads = threads;
  io::FramesInMemory source(frames);
  return sim::replay_footage(source, options, sink);
}

/// Every frame measured alike: time, status, validity, tracking, phi, beta, tags read.
void expect_same(const Collect& reference, const Collect& other) {
  ASSERT_EQ(other.measurements.size(), reference.measurements.size());
  for (std::size_t i = 0; i < reference.measurements.size(); ++i) {
    const perception::Measurement &a = reference.measurements[i], &b = other.measurements[i];
    ASSERT_EQ(a.time, b.time) << "frame " << i;
    ASSERT_EQ(a.status, b.status) << "frame " << i;
    ASSERT_EQ(a.valid, b.valid) << "frame " << i;
    ASSERT_EQ(a.tracked, b.tracked) << "frame " << i;
    ASSERT_EQ(a.phi, b.phi) << "frame " << i;
    ASSERT_EQ(a.beta, b.beta) << "frame " << i;
    ASSERT_EQ(a.tags.size(), b.tags.size()) << "frame " << i;
  }
}

void expect_same_measurements(bool with_pose) {
  ASSERT_TRUE(fs::exists(kVtest)) << kVtest << " is missing: tools/setup.sh installs opencv-doc";
  const std::vector<perception::Frame> frames = comes_and_goes(with_pose);
  Collect one, two, three;
  const sim::ReplaySummary s1 = replay(frames, 1, one);
  const sim::ReplaySummary s2 = replay(frames, 2, two);
  const sim::ReplaySummary s3 = replay(frames, 3, three);
  ASSERT_EQ(one.measurements.size(), frames.size());
  // The clip is measured (acquired twice, tracked between), the recording is not.
  EXPECT_GT(s1.valid, 500u);
  EXPECT_GT(s1.frames_acquiring, 60u);  // measured 66: the recording, then the track lost on it
  EXPECT_GT(s1.frames_tracking, 500u);
  EXPECT_EQ(s1.frames_perceived_again, 0u);
  for (const sim::ReplaySummary* s : {&s2, &s3}) {
    EXPECT_EQ(s->frames_acquiring, s1.frames_acquiring);
    EXPECT_EQ(s->frames_tracking, s1.frames_tracking);
    EXPECT_GT(s->frames_perceived_again, 0u);  // where the clip starts, frames were ahead
  }
  for (const Collect* c : {&two, &three}) expect_same(one, *c);
}

}  // namespace

TEST(ReplayThreads, SeveralThreadsMeasureAsOneAsTheTargetComesAndGoes) { expect_same_measurements(false); }

TEST(ReplayThreads, SeveralThreadsMeasureAsOneWithTheCameraPoseToo) { expect_same_measurements(true); }

namespace {

/// The recording's first 40 frames, then the sample clip shrunk by `scale` into their
/// middle: its tags small enough that a coarse look (every pixel of two) misses them where
/// a first look finds them.
std::vector<perception::Frame> small_target_enters(double scale) {
  std::vector<perception::Frame> recording, clip;
  io::VideoFileSource video(kVtest.string());
  for (perception::Frame f; recording.size() < 40 && video.next(f);) {
    f.image = f.image(cv::Rect(64, 48, 640, 480)).clone();
    recording.push_back(f);
  }
  io::VideoFileSource sample((kFootageSample / "clip.mp4").string());
  for (perception::Frame f; sample.next(f);) {
    perception::Frame e = recording[clip.size() % recording.size()];
    e.image = e.image.clone();
    cv::Mat small;
    cv::resize(f.image, small, cv::Size(), scale, scale, cv::INTER_AREA);
    small.copyTo(e.image(cv::Rect((640 - small.cols) / 2, (480 - small.rows) / 2, small.cols, small.rows)));
    clip.push_back(e);
  }
  std::vector<perception::Frame> out = recording;
  out.insert(out.end(), clip.begin(), clip.end());
  for (std::size_t i = 0; i < out.size(); ++i) out[i].time = static_cast<double>(i) / 30.0;
  return out;
}

sim::ReplaySummary replay_with_looks(const std::vector<perception::Frame>& frames, int threads, int first_look_every,
                                     Collect& sink) {
  sim::ReplayOptions options;
  options.camera = io::load_calibration((kFootageSample / "camera.yaml").string());
  options.threads = threads;
  options.perception.acquisition_first_look_every = first_look_every;
  io::FramesInMemory source(frames);
  return sim::replay_footage(source, options, sink);
}

}  // namespace

// Acquiring, most frames take the coarse tag look; one that finds nothing is held until
// the next first look, and where that one finds the target the frames before it are
// looked at again. So the measurements are those of a first look on every frame, on every
// frame, where the target's tags are small enough for the coarse look to miss them (the
// clip shrunk to 0.35 and 0.4: tags of 13-18 px), and where it finds them (0.5: 18-24 px).
TEST(ReplayThreads, CoarseLooksTheNextFirstLookOverturnsAreLookedAgain) {
  ASSERT_TRUE(fs::exists(kVtest)) << kVtest << " is missing: tools/setup.sh installs opencv-doc";
  std::size_t redone = 0;
  for (double scale : {0.35, 0.4, 0.5}) {
    SCOPED_TRACE("the clip at " + std::to_string(scale));
    const std::vector<perception::Frame> frames = small_target_enters(scale);
    Collect every, coarse1, coarse2;
    const sim::ReplaySummary s_every = replay_with_looks(frames, 1, 1, every);
    const sim::ReplaySummary s1 = replay_with_looks(frames, 1, 3, coarse1);
    const sim::ReplaySummary s2 = replay_with_looks(frames, 2, 3, coarse2);
    EXPECT_EQ(s_every.coarse_looks_redone, 0u);
    EXPECT_EQ(s1.coarse_looks_redone, s2.coarse_looks_redone);
    EXPECT_GT(s_every.valid, 200u);  // measured 234, 299, 301
    redone += s1.coarse_looks_redone;
    for (const Collect* c : {&coarse1, &coarse2}) expect_same(every, *c);
  }
  EXPECT_GT(redone, 0u);  // measured 2 + 1: the coarse look did miss tags the next first look found
}
