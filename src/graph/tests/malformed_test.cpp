// Malformed input for every reader: each case must fail with a Status that names the file and
// (where there is one) the line, never crash, never skip the bad part and succeed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>

#include "chorus/graph/g2o.h"
#include "chorus/graph/g2o_dir.h"
#include "chorus/graph/io.h"
#include "chorus/graph/kimera_csv.h"
#include "chorus/graph/toro.h"
#include "chorus/graph/trajectory.h"
#include "chorus/graph/vertigo.h"
#include "chorus/testing/data.h"

namespace chorus {
namespace {

namespace fs = std::filesystem;

using Reader = std::function<Status(const std::string& path)>;

template <typename T>
Status StatusOf(const Result<T>& r) {
  return r.ok() ? Status::Ok() : r.status();
}

const Reader kG2o = [](const std::string& p) { return StatusOf(ReadG2o(p)); };
const Reader kToro = [](const std::string& p) { return StatusOf(ReadToro(p)); };
const Reader kCsv = [](const std::string& p) { return StatusOf(ReadKimeraCsv(p)); };
const Reader kTum = [](const std::string& p) { return StatusOf(ReadTum(p)); };
const Reader kAny = [](const std::string& p) { return StatusOf(ReadPoseGraph(p)); };

struct Case {
  std::string name;
  std::string content;
  int line;  // expected line in the message; 0: the file name suffices (empty files)
};

const std::string kGarbage = std::string(
    "\x7f"
    "ELF\x02\x01\x01\0\0\0\xff\xfe\n\x01\x02",
    16);

void RunCases(const std::string& format, const Reader& read, const std::string& ext,
              const std::vector<Case>& cases) {
  const fs::path dir = testing::MakeTempDir("malformed-" + format);
  for (const Case& c : cases) {
    SCOPED_TRACE(format + " / " + c.name);
    const std::string path = (dir / ("case" + ext)).string();
    std::ofstream(path, std::ios::binary) << c.content;
    const Status st = read(path);
    ASSERT_FALSE(st.ok()) << "accepted malformed input";
    const std::string expected = c.line > 0 ? path + ":" + std::to_string(c.line) : path;
    EXPECT_NE(st.message().find(expected), std::string::npos)
        << "message does not name " << expected << ": " << st.message();
  }
}

const std::string kE2 = " 1 0 0 1 0 0 1 0 1";  // EDGE_SE2 measurement tail with identity info
std::string Se3Info() { return " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1"; }

TEST(Malformed, G2o) {
  const std::string v2 = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n";
  RunCases("g2o", kG2o, ".g2o",
           {
               {"empty file", "", 0},
               {"only comments", "# nothing\n\n", 0},
               {"truncated vertex", "VERTEX_SE3:QUAT 0 0 0 0 0 0\n", 1},
               {"truncated edge", v2 + "EDGE_SE2 0 1 1 0 0 1 0\n", 3},
               {"extra token", "VERTEX_SE2 0 0 0 0 5\n", 1},
               {"nan", "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 nan 0 0\n", 2},
               {"inf information", v2 + "EDGE_SE2 0 1 1 0 0 inf 0 0 1 0 1\n", 3},
               {"not positive definite", v2 + "EDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1\n", 3},
               {"zero information", v2 + "EDGE_SE2 0 1 1 0 0 0 0 0 0 0 0\n", 3},
               {"unknown tag", v2 + "VERTEX_XYZ 2 0 0 0\n", 3},
               {"word for a number", "VERTEX_SE2 0 zero 0 0\n", 1},
               {"duplicate vertex", "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 1 1\n", 2},
               {"missing vertex", "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 7" + kE2 + "\n", 2},
               {"self loop", v2 + "EDGE_SE2 1 1" + kE2 + "\n", 3},
               {"non-unit quaternion", "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 2\n", 1},
               {"zero quaternion",
                "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n"
                "EDGE_SE3:QUAT 0 1 0 0 0 0 0 0 0" +
                    Se3Info() + "\n",
                3},
               {"negative id", "VERTEX_SE2 -3 0 0 0\n", 1},
               {"overflowing id", "VERTEX_SE2 99999999999999999999999 0 0 0\n", 1},
               {"absurd plain id", "VERTEX_SE2 1152921504606846976 0 0 0\n", 1},
               {"mixed key kinds", "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 6989586621679009793 0 0 0\n", 2},
               {"mixed dimensions", "VERTEX_SE2 0 0 0 0\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n", 2},
               {"FIX of unknown vertex", v2 + "FIX 9\n", 3},
               {"binary garbage", kGarbage, 1},
           });
}

TEST(Malformed, Toro) {
  const std::string v2 = "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\n";
  const std::string info3 = " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";
  RunCases("toro", kToro, ".graph",
           {
               {"empty file", "", 0},
               {"truncated vertex", "VERTEX3 0 0 0 0 0 0\n", 1},
               {"truncated edge", v2 + "EDGE2 0 1 1 0 0 1 0 1\n", 3},
               {"nan", "VERTEX2 0 nan 0 0\n", 1},
               {"inf", v2 + "EDGE2 0 1 1 0 0 1 0 1 1 0 -inf\n", 3},
               {"not positive definite", v2 + "EDGE2 0 1 1 0 0 1 0 1 -1 0 0\n", 3},
               {"not positive definite 3D",
                "EDGE3 0 1 1 0 0 0 0 0 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 -1 0 1\n", 1},
               {"g2o tag in a TORO file", "VERTEX_SE2 0 0 0 0\n", 1},
               {"duplicate vertex", "VERTEX2 4 0 0 0\nVERTEX2 4 0 0 0\n", 2},
               {"missing vertex", v2 + "EDGE2 0 5 1 0 0 1 0 1 1 0 0\n", 3},
               {"gimbal lock", "EDGE3 0 1 0 0 0 0 1.5707963267948966 0" + info3 + "\n", 1},
               {"absurd id", "VERTEX2 72057594037927936 0 0 0\n", 1},
               {"mixed dimensions", "VERTEX2 0 0 0 0\nVERTEX3 1 0 0 0 0 0 0\n", 2},
               {"binary garbage", kGarbage, 1},
           });
}

const std::string kHeader =
    "robot_src,pose_src,robot_dst,pose_dst,qx,qy,qz,qw,tx,ty,tz,kappa,tau,is_known_inlier,"
    "weight\n";
const std::string kRow = "0,0,0,1,0,0,0,1,1,0,0,100,10,1,1\n";

TEST(Malformed, KimeraCsv) {
  RunCases("csv", kCsv, ".csv",
           {
               {"empty file", "", 0},
               {"header only", kHeader, 0},
               {"no header", kRow, 1},
               {"wrong header", "a,b,c\n" + kRow, 1},
               {"truncated row", kHeader + "0,0,0,1,0,0,0,1,1,0\n", 2},
               {"extra field", kHeader + "0,0,0,1,0,0,0,1,1,0,0,100,10,1,1,7\n", 2},
               {"nan", kHeader + kRow + "0,1,0,2,0,0,0,1,nan,0,0,100,10,1,1\n", 3},
               {"inf", kHeader + "0,0,0,1,0,0,0,1,1,0,0,inf,10,1,1\n", 2},
               {"zero kappa", kHeader + "0,0,0,1,0,0,0,1,1,0,0,0,10,1,1\n", 2},
               {"negative tau", kHeader + "0,0,0,1,0,0,0,1,1,0,0,100,-10,1,1\n", 2},
               {"inlier flag word", kHeader + "0,0,0,1,0,0,0,1,1,0,0,100,10,yes,1\n", 2},
               {"weight out of range", kHeader + "0,0,0,1,0,0,0,1,1,0,0,100,10,1,1.5\n", 2},
               {"empty field", kHeader + "0,0,,1,0,0,0,1,1,0,0,100,10,1,1\n", 2},
               {"non-unit quaternion", kHeader + "0,0,0,1,0,0,0,3,1,0,0,100,10,1,1\n", 2},
               {"self loop", kHeader + "0,4,0,4,0,0,0,1,1,0,0,100,10,1,1\n", 2},
               {"absurd robot", kHeader + "70000,0,0,1,0,0,0,1,1,0,0,100,10,1,1\n", 2},
               {"absurd pose", kHeader + "0,72057594037927936,0,1,0,0,0,1,1,0,0,100,10,1,1\n", 2},
               {"negative pose", kHeader + "0,-1,0,1,0,0,0,1,1,0,0,100,10,1,1\n", 2},
               {"binary garbage", kGarbage, 1},
               {"garbage after header", kHeader + kGarbage, 2},
           });
}

TEST(Malformed, Tum) {
  RunCases("tum", kTum, ".txt",
           {
               {"empty file", "", 0},
               {"truncated", "1.0 0 0 0 0 0 0\n", 1},
               {"nan", "1.0 0 0 0 0 0 0 1\n2.0 0 nan 0 0 0 0 1\n", 2},
               {"non-unit quaternion", "1.0 0 0 0 0 0 0 5\n", 1},
               {"bad timestamp", "1.0x 0 0 0 0 0 0 1\n", 1},
               {"repeated timestamp", "1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n", 2},
               {"binary garbage", kGarbage, 1},
           });
}

TEST(Malformed, VertigoGroundTruth) {
  struct VCase {
    std::string name, poses, edges, file;
    int line;
  };
  const std::string poses = "0 0 0 0\n1 1 0 0\n";
  const std::vector<VCase> cases = {
      {"empty poses", "", "", "poses.txt", 0},
      {"truncated pose", "0 0 0\n", "", "poses.txt", 1},
      {"duplicate pose", "0 0 0 0\n0 1 0 0\n", "", "poses.txt", 2},
      {"nan pose", "0 0 0 0\n1 nan 0 0\n", "", "poses.txt", 2},
      {"missing pose", poses, "0 9 1 0 0 1 0 0 1 0 1\n", "edges.txt", 1},
      {"truncated edge", poses, "0 1 1 0 0 1 0 0 1 0\n", "edges.txt", 1},
      {"not positive definite", poses, "0 1 1 0 0 1 0 0 1 0 -1\n", "edges.txt", 1},
      {"absurd id", "72057594037927936 0 0 0\n", "", "poses.txt", 1},
      {"binary garbage", poses, kGarbage, "edges.txt", 1},
  };
  for (const VCase& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path dir = testing::MakeTempDir("malformed-vertigo");
    std::ofstream(dir / "poses.txt", std::ios::binary) << c.poses;
    std::ofstream(dir / "edges.txt", std::ios::binary) << c.edges;
    auto g = ReadVertigoGroundTruth(dir.string());
    ASSERT_FALSE(g.ok());
    std::string expected = (dir / c.file).string();
    if (c.line > 0) expected.append(":").append(std::to_string(c.line));
    EXPECT_NE(g.status().message().find(expected), std::string::npos) << g.status().message();
  }
}

TEST(Malformed, DirectoriesNameTheBadFile) {
  // Kimera CSV directory with a bad row in robot1's file.
  const fs::path csv = testing::MakeTempDir("malformed-csvdir");
  fs::create_directories(csv / "robot0");
  fs::create_directories(csv / "robot1");
  std::ofstream(csv / "robot0/measurements.csv") << kHeader << kRow;
  std::ofstream(csv / "robot1/measurements.csv")
      << kHeader << "1,0,1,1,0,0,0,1,1,0,0,100,10,1,1\n1,1,1,2,0,0,0,1,nan,0,0,100,10,1,1\n";
  auto g = ReadKimeraCsv(csv.string());
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.status().message().find("robot1/measurements.csv:3"), std::string::npos)
      << g.status().message();
  // A robot folder without its file is an error, not skipped.
  fs::create_directories(csv / "robot2");
  std::ofstream(csv / "robot1/measurements.csv") << kHeader;
  auto missing = ReadKimeraCsv(csv.string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("robot2"), std::string::npos);

  // Per-robot g2o directory with a bad line in 1.g2o.
  const fs::path g2o = testing::MakeTempDir("malformed-g2odir");
  const uint64_t a0 = ToSymbolKey({0, 0}), b0 = ToSymbolKey({1, 0});
  std::ofstream(g2o / "0.g2o") << "VERTEX_SE3:QUAT " << a0 << " 0 0 0 0 0 0 1\n";
  std::ofstream(g2o / "1.g2o") << "VERTEX_SE3:QUAT " << b0 << " 0 0 0 0 0 0 1\n"
                               << "EDGE_SE3:QUAT " << a0 << " " << b0 << " 1 0 0 0 0 0 1"
                               << " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 -1 0 1\n";
  auto d = ReadG2oDirectory(g2o.string());
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("1.g2o:2"), std::string::npos) << d.status().message();
  // Garbage without a known extension through the dispatcher.
  const fs::path any = testing::MakeTempDir("malformed-any");
  std::ofstream(any / "graph", std::ios::binary) << kGarbage;
  const Status st = kAny((any / "graph").string());
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find((any / "graph").string() + ":1"), std::string::npos) << st.message();
}

// Random corruptions of valid files: every reader either succeeds or fails naming its input;
// nothing crashes. In memory (the Parse* entry points) except for the dispatcher, which needs a
// file.
using StreamReader = std::function<Status(std::istream& in, const std::string& source)>;

TEST(Malformed, RandomCorruptionsNeverCrash) {
  const std::string g2o =
      "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n"
      "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1" +
      Se3Info() + "\nFIX 0\n";
  const std::string toro =
      "VERTEX3 0 0 0 0 0 0 0\nVERTEX3 1 1 0 0 0 0 0\n"
      "EDGE3 0 1 1 0 0 0 0 0" +
      Se3Info() + "\n";
  const std::string csv = kHeader + kRow + "0,1,1,0,0,0,0,1,2,0,0,100,10,0,0.5\n";
  const std::string tum = "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n";
  const StreamReader parse_g2o = [](std::istream& in, const std::string& src) {
    return StatusOf(ParseG2o(in, src));
  };
  const StreamReader parse_toro = [](std::istream& in, const std::string& src) {
    return StatusOf(ParseToro(in, src));
  };
  const StreamReader parse_csv = [](std::istream& in, const std::string& src) {
    return StatusOf(ParseKimeraCsv(in, src));
  };
  const StreamReader parse_tum = [](std::istream& in, const std::string& src) {
    return StatusOf(ParseTum(in, src));
  };
  const fs::path dir = testing::MakeTempDir("malformed-fuzz");
  const std::string any_path = (dir / "graph").string();
  const StreamReader via_file = [&](std::istream& in, const std::string&) {
    std::ofstream(any_path, std::ios::binary | std::ios::trunc) << in.rdbuf();
    return kAny(any_path);
  };
  const std::vector<std::tuple<std::string, std::string, StreamReader, int>> inputs = {
      {"g2o", g2o, parse_g2o, 2000},
      {"toro", toro, parse_toro, 2000},
      {"csv", csv, parse_csv, 2000},
      {"tum", tum, parse_tum, 2000},
      {any_path, g2o, via_file, 50}};
  std::mt19937_64 rng(42);
  const std::string alphabet = "0123456789 .-+eE,\n\tnaifVERTX_S:Q\x01\xff";
  for (const auto& [name, text, read, trials] : inputs) {
    size_t failures = 0;
    for (int trial = 0; trial < trials; ++trial) {
      std::string s = text;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !s.empty(); ++e) {
        const size_t pos = rng() % s.size();
        switch (rng() % 3) {
          case 0:
            s[pos] = alphabet[rng() % alphabet.size()];
            break;
          case 1:
            s.erase(pos, 1 + rng() % 8);
            break;
          default:
            s.insert(pos, 1, alphabet[rng() % alphabet.size()]);
        }
      }
      std::istringstream in(s);
      const Status st = read(in, name);
      if (!st.ok()) {
        ++failures;
        EXPECT_NE(st.message().find(name), std::string::npos) << name << ": " << st.message();
      }
    }
    EXPECT_GT(failures, 0u) << name << ": no corruption was detected";
  }
}

}  // namespace
}  // namespace chorus
