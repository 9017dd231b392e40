#include "chorus/vision/vocabulary.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>
#include <random>

#include "chorus/testing/data.h"
#include "synthetic.h"

namespace chorus::vision {
namespace {

using testing::FlipBits;
using testing::RandomDescriptor;

// Images made of noisy copies of a few "prototype" descriptors: a structure k-majority must find.
std::vector<std::vector<Descriptor>> ClusteredImages(std::mt19937_64& rng, int images,
                                                     int per_image, int prototypes) {
  std::vector<Descriptor> proto;
  for (int p = 0; p < prototypes; ++p) proto.push_back(RandomDescriptor(rng));
  std::uniform_int_distribution<int> pick(0, prototypes - 1);
  std::vector<std::vector<Descriptor>> out(images);
  for (auto& im : out) {
    for (int i = 0; i < per_image; ++i) im.push_back(FlipBits(proto[pick(rng)], 10, rng));
  }
  return out;
}

Vocabulary SmallVocabulary(uint64_t seed = 42) {
  std::mt19937_64 rng(seed);
  VocabularyTrainOptions o;
  o.k = 4;
  o.L = 3;
  return *Vocabulary::Train(ClusteredImages(rng, 20, 100, 16), o);
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(Vocabulary, TrainingFindsTheClusters) {
  std::mt19937_64 rng(1);
  auto images = ClusteredImages(rng, 30, 100, 8);
  VocabularyTrainOptions o;
  o.k = 8;
  o.L = 1;
  VocabularyTrainSummary s;
  auto v = Vocabulary::Train(images, o, &s);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->num_words(), 8u);
  EXPECT_EQ(s.stop, VocabularyTrainSummary::StopReason::kConverged);
  EXPECT_EQ(s.descriptors, 3000u);
  EXPECT_FALSE(s.BriefReport().empty());
  // Noisy copies of one prototype all fall into one word.
  std::mt19937_64 rng2(1);
  const Descriptor proto = RandomDescriptor(rng2);  // same first prototype as ClusteredImages
  const WordId w = v->Transform(proto);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(v->Transform(FlipBits(proto, 10, rng2)), w);
}

TEST(Vocabulary, TrainingIsDeterministicAndSeedDependent) {
  EXPECT_TRUE(SmallVocabulary(42) == SmallVocabulary(42));
  std::mt19937_64 rng(42);
  auto images = ClusteredImages(rng, 20, 100, 16);
  VocabularyTrainOptions o;
  o.k = 4;
  o.L = 3;
  o.seed = 99;
  EXPECT_FALSE(*Vocabulary::Train(images, o) == SmallVocabulary(42));
}

TEST(Vocabulary, BowVectorsAreNormalizedAndScoreLikeDbow2) {
  const Vocabulary v = SmallVocabulary();
  std::mt19937_64 rng(42);
  auto images = ClusteredImages(rng, 20, 100, 16);
  FeatureVector fv;
  const BowVector a = v.Transform(images[0], &fv, 1);
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a.Validate(v.num_words(), "a").ok());
  double sum = 0;
  for (const BowEntry& e : a.entries) sum += e.weight;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_NEAR(ScoreL1(a, a), 1.0, 1e-5);
  const BowVector b = v.Transform(images[1]);
  const double s = ScoreL1(a, b);
  EXPECT_GT(s, 0.0);
  EXPECT_LT(s, 1.0);
  EXPECT_DOUBLE_EQ(s, ScoreL1(b, a));
  // 1 - 0.5 |a - b|_1 (DBoW2's definition) equals the min-sum form.
  double l1 = 0;
  size_t i = 0, j = 0;
  while (i < a.size() || j < b.size()) {
    if (j == b.size() || (i < a.size() && a.entries[i].word < b.entries[j].word)) {
      l1 += a.entries[i++].weight;
    } else if (i == a.size() || b.entries[j].word < a.entries[i].word) {
      l1 += b.entries[j++].weight;
    } else {
      l1 += std::abs(a.entries[i++].weight - b.entries[j++].weight);
    }
  }
  EXPECT_NEAR(s, 1.0 - 0.5 * l1, 1e-5);
  // The direct index covers every (non-stopped) feature once, under level-1 nodes.
  EXPECT_TRUE(fv.Validate(images[0].size(), "fv").ok());
  EXPECT_LE(fv.features.size(), images[0].size());
  EXPECT_LE(fv.num_nodes(), 4u);
}

TEST(Vocabulary, BinaryRoundTripAndCorruption) {
  const Vocabulary v = SmallVocabulary();
  const std::vector<uint8_t> bytes = v.ToBytes();
  auto back = Vocabulary::FromBytes(bytes, "mem");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(*back == v);
  const auto dir = ::chorus::testing::MakeTempDir("vocab");
  const std::string path = (dir / "v.voc").string();
  ASSERT_TRUE(v.Save(path).ok());
  VocabularyFormat format;
  auto loaded = Vocabulary::Load(path, &format);
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(format, VocabularyFormat::kChorusBinary);
  EXPECT_TRUE(*loaded == v);
  // Every truncation and a flipped byte anywhere are errors, never crashes.
  for (size_t n = 0; n < bytes.size(); n += std::max<size_t>(1, bytes.size() / 97)) {
    EXPECT_FALSE(Vocabulary::FromBytes(std::span(bytes.data(), n), "cut").ok()) << n;
  }
  std::mt19937_64 rng(5);
  for (int t = 0; t < 50; ++t) {
    std::vector<uint8_t> bad = bytes;
    bad[rng() % bad.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
    EXPECT_FALSE(Vocabulary::FromBytes(bad, "flip").ok());
  }
}

TEST(Vocabulary, FromNodesRejectsBrokenTrees) {
  Vocabulary::NodeRecord a{1, 0, 1.f, {}}, b{2, 0, 1.f, {}}, c{3, 1, 1.f, {}};
  EXPECT_TRUE(
      Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {a, b, c}, {2, 3}, "ok")
          .ok());
  // Cycle 1 <-> 3 detached from the root.
  Vocabulary::NodeRecord c1{1, 3, 1.f, {}};
  EXPECT_FALSE(Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {c1, b, c},
                                     {2, 3}, "cycle")
                   .ok());
  // A word on an inner node, a missing word, a repeated id, a NaN weight, a bad parent.
  EXPECT_FALSE(Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {a, b, c},
                                     {1, 3}, "inner")
                   .ok());
  EXPECT_FALSE(Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {a, b, c}, {2},
                                     "missing")
                   .ok());
  EXPECT_FALSE(Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {a, a, c},
                                     {2, 3}, "repeat")
                   .ok());
  Vocabulary::NodeRecord nan_w{2, 0, NAN, {}};
  EXPECT_FALSE(Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {a, nan_w, c},
                                     {2, 3}, "nan")
                   .ok());
  Vocabulary::NodeRecord far{3, 99, 1.f, {}};
  EXPECT_FALSE(Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL1, {a, b, far},
                                     {2, 3}, "parent")
                   .ok());
  EXPECT_FALSE(
      Vocabulary::FromNodes(2, 2, WeightingType::kTfIdf, ScoringType::kL2, {a, b, c}, {2, 3}, "l2")
          .ok());
}

TEST(Vocabulary, TrainingRejectsBadInput) {
  VocabularyTrainOptions o;
  EXPECT_FALSE(Vocabulary::Train({}, o).ok());
  EXPECT_FALSE(Vocabulary::Train({{}, {}}, o).ok());
  o.k = 1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_FALSE(Vocabulary::Train({{Descriptor{}}}, o).ok());
}

TEST(Vocabulary, ImportsKimeraDbow2Yaml) {
  CHORUS_REQUIRE_DATA("vocab/kimera_small_voc.yml.gz");
  VocabularyFormat format;
  auto v = Vocabulary::Load(::chorus::testing::DataPath("vocab/kimera_small_voc.yml.gz"), &format);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(format, VocabularyFormat::kDbow2Yaml);
  EXPECT_EQ(v->k(), 9);
  EXPECT_EQ(v->L(), 3);
  EXPECT_EQ(v->weighting(), WeightingType::kTfIdf);
  EXPECT_EQ(v->num_words(), 692u);  // wordId 0..691 in the file
  EXPECT_GT(v->num_nodes(), v->num_words());
  EXPECT_LE(v->max_depth(), 3);
  // The file's first leaf weights are ln(2) and ln(4) (tf-idf idf values).
  float max_w = 0;
  for (WordId w = 0; w < v->num_words(); ++w) max_w = std::max(max_w, v->WordWeight(w));
  EXPECT_GT(max_w, 0.69f);
  // Survives a round trip through the Chorus format unchanged.
  auto back = Vocabulary::FromBytes(v->ToBytes(), "mem");
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(*back == *v);
}

// A gzip file of `text` (the import reads through zlib).
void WriteGz(const std::string& path, const std::string& text) {
  gzFile f = gzopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())),
            static_cast<int>(text.size()));
  gzclose(f);
}

TEST(Vocabulary, ImportsDbow2TextAndYamlOfTheSameTree) {
  // A 2-level tree written in both DBoW2 formats by hand: root -> {1, 2}, 1 -> {3, 4}.
  const std::string d1 =
      "1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32";
  const std::string d2 =
      "200 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32";
  const std::string text =
      "2 2 0 0\n0 0 " + d1 + " 0\n0 1 " + d2 + " 0.5\n1 1 " + d1 + " 0.25\n1 1 " + d2 + " 0.75\n";
  const std::string yaml =
      "%YAML:1.0\n---\nvocabulary:\n   k: 2\n   L: 2\n   scoringType: 0\n   weightingType: 0\n"
      "   nodes:\n      - { nodeId:1, parentId:0, weight:0.,\n          descriptor:\"" +
      d1 +
      "\" }\n"
      "      - { nodeId:2, parentId:0, weight:5.0000000000000000e-01,\n          descriptor:\"" +
      d2 +
      "\" }\n"
      "      - { nodeId:3, parentId:1, weight:0.25, descriptor:\"" +
      d1 +
      "\" }\n"
      "      - { nodeId:4, parentId:1, weight:0.75, descriptor:\"" +
      d2 +
      "\" }\n"
      "   words:\n      - { wordId:1, nodeId:3 }\n      - { wordId:0, nodeId:2 }\n      - { "
      "wordId:2, nodeId:4 }\n";
  const auto dir = ::chorus::testing::MakeTempDir("dbow2");
  WriteText((dir / "voc.txt").string(), text);
  WriteGz((dir / "voc.yml.gz").string(), yaml);
  VocabularyFormat ft, fy;
  auto t = Vocabulary::Load((dir / "voc.txt").string(), &ft);
  auto y = Vocabulary::Load((dir / "voc.yml.gz").string(), &fy);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_TRUE(y.ok()) << y.status().ToString();
  EXPECT_EQ(ft, VocabularyFormat::kDbow2Text);
  EXPECT_EQ(fy, VocabularyFormat::kDbow2Yaml);
  EXPECT_EQ(t->num_words(), 3u);
  EXPECT_EQ(y->num_words(), 3u);
  // Text assigns word ids in node order (2, 3, 4); the YAML lists them explicitly (3, 2, 4).
  EXPECT_FLOAT_EQ(t->WordWeight(0), 0.5f);
  EXPECT_FLOAT_EQ(y->WordWeight(1), 0.25f);
  Descriptor probe;
  for (int i = 0; i < 32; ++i) probe[i] = static_cast<uint8_t>(i + 1);
  EXPECT_EQ(t->Transform(probe), 1u);  // node 3 in the text numbering
  EXPECT_EQ(y->Transform(probe), 1u);  // node 3 is word 1 in the YAML
}

TEST(Vocabulary, ExportsToDbow2FormatsAndImportsBack) {
  const Vocabulary v = SmallVocabulary();
  const auto dir = ::chorus::testing::MakeTempDir("export");
  for (const std::string name : {"v.yml.gz", "v.yml", "v.txt", "v.txt.gz"}) {
    const std::string path = (dir / name).string();
    const bool yaml = name.find(".yml") != std::string::npos;
    ASSERT_TRUE((yaml ? v.SaveDbow2Yaml(path) : v.SaveDbow2Text(path)).ok()) << name;
    VocabularyFormat f;
    auto back = yaml ? Vocabulary::Load(path, &f) : Vocabulary::ImportDbow2Text(path);
    ASSERT_TRUE(back.ok()) << name << ": " << back.status().ToString();
    EXPECT_TRUE(*back == v) << name;
  }
}

TEST(Vocabulary, HostileDbow2FilesFailWithLineNumbers) {
  const auto dir = ::chorus::testing::MakeTempDir("dbow2bad");
  const std::string d =
      "1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32";
  struct Case {
    std::string name, content, expect;
  };
  const std::vector<Case> cases = {
      {"short.txt", "2 2 0 0\n0 1 1 2 3 0.5\n", ":2"},  // 3 descriptor bytes
      {"byte.txt", "2 2 0 0\n0 1 " + d.substr(0, d.size() - 2) + "300 0.5\n", ":2"},
      {"header.txt", "ten 2 0 0\n", ":1"},
      {"cycle.txt", "2 2 0 0\n2 1 " + d + " 0.5\n1 1 " + d + " 0.5\n", ":2"},
      {"scoring.txt", "2 2 9 0\n", ":1"},
      {"nan.txt", "2 2 0 0\n0 1 " + d + " nan\n", ":2"},
      {"bad.yml",
       "%YAML:1.0\nvocabulary:\n   k: 2\n   L: 2\n   scoringType: 0\n   weightingType: 0\n"
       "   nodes:\n      - { nodeId:1, parentId:0, weight:0., descriptor:\"1 2 3\" }\n",
       ":8"},
      {"open.yml", "%YAML:1.0\nvocabulary:\n   k: 2\n   nodes:\n      - { nodeId:1, parentId:0,\n",
       ":5"},
      {"nohdr.yml", "%YAML:1.0\nvocabulary:\n   nodes:\n   words:\n", "missing"},
  };
  for (const Case& c : cases) {
    const std::string path = (dir / c.name).string();
    WriteText(path, c.content);
    auto v = Vocabulary::Load(path);
    ASSERT_FALSE(v.ok()) << c.name;
    EXPECT_NE(v.status().message().find(c.expect), std::string::npos)
        << c.name << ": " << v.status().ToString();
  }
  // A truncated gzip stream.
  const std::string yaml_path = (dir / "cut.yml.gz").string();
  WriteGz(yaml_path, std::string(200000, 'x'));
  std::ifstream in(yaml_path, std::ios::binary);
  std::string gz((std::istreambuf_iterator<char>(in)), {});
  WriteText(yaml_path, gz.substr(0, gz.size() / 2));
  EXPECT_FALSE(Vocabulary::Load(yaml_path).ok());
  EXPECT_FALSE(Vocabulary::Load((dir / "absent.voc").string()).ok());
  WriteText((dir / "empty.voc").string(), "");
  EXPECT_FALSE(Vocabulary::Load((dir / "empty.voc").string()).ok());
}

}  // namespace
}  // namespace chorus::vision
