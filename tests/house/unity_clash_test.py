#!/usr/bin/env python3
"""tools/house_sizes.py finds the file-local helpers a unity batch would overload: two
files of one folder, each with its own read_file in an anonymous namespace (of two
signatures, so they compile together and one file's call can take the other's), and a
static twice beside an anonymous one; a class's member of the same name, a name in a
named namespace and gtest's TEST bodies are not findings.
Usage: unity_clash_test.py TOOLS_HOUSE_SIZES_PY"""
import os
import subprocess
import sys
import tempfile

FILES = {
    "sim/src/a.cpp": """namespace enclose::sim {
namespace {
std::string read_file(const std::string& p) { return p; }
struct Reader {
  int helper(int x) { return x; }
};
}  // namespace
int shared(int x) { return x; }
static int twice(int x) { return 2 * x; }
TEST(Suite, Case) { EXPECT_TRUE(true); }
}  // namespace enclose::sim
""",
    "sim/src/b.cpp": """namespace {
std::string read_file(const std::filesystem::path& p) { return p.string(); }
long twice(long x) { return 2 * x; }
}  // namespace
static int helper(double x) { return static_cast<int>(x); }
namespace enclose {
int shared(int x) { return x + 1; }
}
TEST(Suite, Other) { EXPECT_TRUE(true); }
""",
}


def main():
    tool = sys.argv[1]
    with tempfile.TemporaryDirectory() as root:
        for rel, text in FILES.items():
            os.makedirs(os.path.dirname(os.path.join(root, rel)), exist_ok=True)
            with open(os.path.join(root, rel), "w") as f:
                f.write(text)
        r = subprocess.run([sys.executable, tool, "--check", root], capture_output=True, text=True)
    lines = r.stdout.splitlines()
    print(r.stdout + r.stderr)
    expected = ["file-local read_file in 2 files of sim/src (one unity batch would overload them): "
                "sim/src/a.cpp:3, sim/src/b.cpp:2",
                "file-local twice in 2 files of sim/src (one unity batch would overload them): "
                "sim/src/a.cpp:9, sim/src/b.cpp:3"]
    ok = r.returncode == 1 and lines == expected
    print("unity_clash_test:", "ok" if ok else "FAILED, expected exit 1 and:\n" + "\n".join(expected))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
