#include "enclose/config/input_checks.hpp"

#include <gtest/gtest.h>

#include "enclose/perception/camera.hpp"

namespace enclose::config {
namespace {

using perception::camera_model_problem;
using perception::CameraModel;

TEST(InputChecks, NumbersAreParsedWhole) {
  EXPECT_EQ(parse_finite_number("0.25"), 0.25);
  EXPECT_EQ(parse_finite_number("  -3e2\r\n"), -300.0);
  for (const char* bad : {"", " ", "0.1junk", "nan", "inf", "-inf", "1e999", "abc", "1,5", "0x", "--1"})
    EXPECT_FALSE(parse_finite_number(bad).has_value()) << "'" << bad << "'";
}

TEST(InputChecks, Utf8IsCheckedAsRfc3629Says) {
  EXPECT_FALSE(invalid_utf8_offset("plain ascii").has_value());
  EXPECT_FALSE(invalid_utf8_offset("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80").has_value());  // é € 😀
  EXPECT_EQ(invalid_utf8_offset("ab\xff"), 2u);                                                // never a UTF-8 byte
  EXPECT_EQ(invalid_utf8_offset("a\xc3"), 1u);                                                 // cut short
  EXPECT_EQ(invalid_utf8_offset("\xc0\xaf"), 0u);                                              // overlong '/'
  EXPECT_EQ(invalid_utf8_offset("x\xed\xa0\x80"), 1u);                                         // a surrogate
  EXPECT_EQ(invalid_utf8_offset("\xf4\x90\x80\x80"), 0u);                                      // past U+10FFFF
  EXPECT_EQ(line_at("a\nb\nc", 4), 3);
}

TEST(InputChecks, ExcerptsStayShortEvenForAnAliasBomb) {
  std::string doc = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n";
  for (char c = 'b'; c <= 'j'; ++c) {
    doc += std::string(1, c) + ": &" + c + " [";
    for (int k = 0; k < 9; ++k) doc += std::string(k ? ", *" : "*") + static_cast<char>(c - 1);
    doc += "]\n";
  }
  const YAML::Node root = YAML::Load(doc);  // 9^10 'lol' once expanded
  const std::string e = yaml_excerpt(root["j"], 60);
  EXPECT_LE(e.size(), 63u);
  EXPECT_EQ(e.substr(e.size() - 3), "...");
  EXPECT_EQ(e.find('\n'), std::string::npos);
  EXPECT_FALSE(find_duplicate_key(root).has_value());                  // and the walk is linear: this returns
  EXPECT_EQ(yaml_excerpt(YAML::Load("'two\nlines'")), "'two lines'");  // folded by YAML itself
  EXPECT_EQ(printable(std::string("a\nb\0c", 5)), "a\\x0ab\\x00c");
}

TEST(InputChecks, DuplicateKeysAreFoundWithTheirPathAndLine) {
  const auto top = find_duplicate_key(YAML::Load("name: a\nduration: 3\nname: b\n"));
  ASSERT_TRUE(top.has_value());
  EXPECT_EQ(top->path, "name");
  EXPECT_EQ(top->line, 3);
  const auto nested = find_duplicate_key(YAML::Load("robots:\n  list:\n    - {pose: [1, 2, 0], pose: [3, 4, 0]}\n"));
  ASSERT_TRUE(nested.has_value());
  EXPECT_EQ(nested->path, "robots.list[0].pose");
  EXPECT_FALSE(find_duplicate_key(YAML::Load("a: {x: 1}\nb: {x: 2}\n")).has_value());
}

TEST(InputChecks, CameraModelsAreBoundedBeforeUse) {
  CameraModel ok;
  EXPECT_EQ(camera_model_problem(ok), "");
  CameraModel wide = ok;
  wide.intrinsics.width = 100000;
  EXPECT_NE(camera_model_problem(wide).find("width = 100000"), std::string::npos);
  CameraModel far = ok;
  far.intrinsics.cx = 1e300;
  EXPECT_NE(camera_model_problem(far).find("cx = 1e+300"), std::string::npos);
  CameraModel nan_k = ok;
  nan_k.distortion.k1 = std::nan("");
  EXPECT_NE(camera_model_problem(nan_k).find("distortion"), std::string::npos);
}

}  // namespace
}  // namespace enclose::config
