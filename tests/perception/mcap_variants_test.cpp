// MCAP files as the MCAP project's conformance suite makes them: six base inputs, each
// written with every valid combination of the optional features (chunks, message and
// chunk indexes, statistics, repeated schemas and channels, attachment and metadata
// indexes, summary offsets, padded records) by tests/bag_oracle/write_mcap_variants.js
// with @mcap/core's record and chunk builders. The reader must give exactly the records
// each file holds, and `bag info`'s figures must be the file's, from its summary or a pass.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "enclose/io/bag.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kSource = ENCLOSE_SOURCE_DIR;

TEST(McapVariants, EveryFeatureCombinationReadsAsWritten) {
  if (std::system("command -v node >/dev/null 2>&1") != 0) GTEST_SKIP() << "Node.js is missing (tools/setup.sh)";
  ASSERT_TRUE(fs::exists(kSource + "/tests/bag_oracle/node_modules/@mcap/core")) << "run `npm ci` in tests/bag_oracle";
  const fs::path dir = fs::temp_directory_path() / ("enclose_mcap_variants_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string write =
      "node '" + kSource + "/tests/bag_oracle/write_mcap_variants.js' '" + dir.string() + "' > /dev/null";
  ASSERT_EQ(std::system(write.c_str()), 0) << write;
  int files = 0, with_summary = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".mcap") continue;
    ++files;
    const std::string name = entry.path().filename().string();
    SCOPED_TRACE(name);
    std::ifstream in(fs::path(entry.path()).replace_extension(".json"));
    const json expected = json::parse(in);

    // The reader: every message in file order, with its channel's topic, encoding, schema.
    enclose::io::BagReader reader(entry.path().string());
    enclose::io::BagMessage m;
    std::size_t k = 0;
    while (reader.next(m)) {
      ASSERT_LT(k, expected["messages"].size());
      const json& e = expected["messages"][k++];
      EXPECT_EQ(*m.topic, e["topic"].get<std::string>());
      EXPECT_EQ(*m.encoding, e["encoding"].get<std::string>());
      EXPECT_EQ(*m.type, e["schema"].get<std::string>());
      EXPECT_EQ(m.log_time, e["log_time"].get<std::int64_t>());
      EXPECT_EQ(std::vector<int>(m.data, m.data + m.size), e["data"].get<std::vector<int>>());
    }
    EXPECT_EQ(k, expected["messages"].size());
    EXPECT_TRUE(reader.warnings().empty()) << reader.warnings().front();
    EXPECT_EQ(reader.attachments(), expected["attachments"].get<std::uint64_t>());
    EXPECT_EQ(reader.metadata(), expected["metadata"].get<std::uint64_t>());

    // bag info: the same topics and counts, from the summary where it says enough.
    const enclose::io::BagInfo info = enclose::io::bag_info(entry.path().string());
    with_summary += info.from_summary;
    EXPECT_EQ(info.messages, expected["messages"].size());
    std::map<std::string, std::uint64_t> counts;
    for (const json& e : expected["messages"]) ++counts[e["topic"].get<std::string>()];
    std::map<std::string, std::uint64_t> listed;
    for (const enclose::io::BagTopic& t : info.topics)
      if (t.count > 0) listed[t.name] = t.count;
    EXPECT_EQ(listed, counts);
    for (const enclose::io::BagTopic& t : info.topics)
      for (const json& e : expected["messages"])
        if (e["topic"] == t.name) {
          EXPECT_EQ(t.serialization_format, e["encoding"].get<std::string>());
          EXPECT_EQ(t.type, e["schema"].get<std::string>());
        }
    if (!expected["messages"].empty()) {
      EXPECT_EQ(info.start_ns, expected["start"].get<std::int64_t>());
      EXPECT_EQ(info.end_ns, expected["end"].get<std::int64_t>());
    }
    // Statistics give the attachment and metadata counts; a pass counts the records.
    if (!info.from_summary || name.find("-st") != std::string::npos) {
      EXPECT_EQ(info.attachments, expected["attachments"].get<std::uint64_t>());
      EXPECT_EQ(info.metadata, expected["metadata"].get<std::uint64_t>());
    }
  }
  EXPECT_EQ(files, 3804);  // 6 bases x 634 valid combinations
  EXPECT_GT(with_summary, 0);
  fs::remove_all(dir);
}

}  // namespace
