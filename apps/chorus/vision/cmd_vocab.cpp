// `chorus vocab train IMAGE_DIR... -o VOCAB`: trains a BoW vocabulary on ORB features.
// `chorus vocab import DBOW2_VOCAB -o VOCAB`: converts a DBoW2 YAML (.yml/.yml.gz) or text
//   (ORBvoc.txt) vocabulary to Chorus's binary format.
// `chorus vocab export VOCAB -o OUT.yml[.gz]|OUT.txt`: writes DBoW2's YAML or text format.
// `chorus vocab info VOCAB`: describes a vocabulary (any supported format).
#include <iostream>

#include "chorus/common/timer.h"
#include "chorus/vision/orb.h"
#include "chorus/vision/vocabulary.h"
#include "command.h"
#include "vision_common.h"

namespace chorus::app {
namespace {

using namespace chorus::vision;

struct TrainArgs {
  std::vector<std::string> dirs;
  std::string output, json, weighting = "tf-idf";
  VocabularyTrainOptions train;
  OrbOptions orb;
  bool no_bucketing = false;
};

int RunTrain(TrainArgs a) {
  const std::string cmd = "vocab train";
  if (!FromString(a.weighting, &a.train.weighting)) {
    return Fail(cmd, "unknown weighting '" + a.weighting + "' (tf-idf, tf, idf, binary)");
  }
  OrbOptions orb = a.orb;
  if (a.no_bucketing) {
    orb.cell_size_px = 0;
    orb.fast_threshold = 20;
  }
  auto extractor = OrbExtractor::Create(orb);
  if (!extractor.ok()) return Fail(cmd, extractor.status().ToString());
  Timer timer;
  std::vector<std::vector<Descriptor>> images;
  size_t descriptors = 0;
  for (const std::string& dir : a.dirs) {
    auto files = vision_cmd::ListImages(dir);
    if (!files.ok()) return Fail(cmd, files.status().ToString());
    for (const std::string& f : *files) {
      auto image = LoadGrayImage(f);
      if (!image.ok()) return Fail(cmd, image.status().ToString());
      auto features = extractor->Extract(*image);
      if (!features.ok()) return Fail(cmd, f + ": " + features.status().ToString());
      descriptors += features->size();
      images.push_back(std::move(features->descriptors));
    }
  }
  const double extract_s = timer.ElapsedSeconds();
  VocabularyTrainSummary summary;
  auto voc = Vocabulary::Train(images, a.train, &summary);
  if (!voc.ok()) return Fail(cmd, voc.status().ToString());
  if (Status st = voc->Save(a.output); !st.ok()) return Fail(cmd, st.ToString());
  std::cout << images.size() << " images, " << descriptors << " descriptors (extraction "
            << extract_s << " s)\n"
            << summary.BriefReport() << "\n"
            << voc->Describe() << "\nwrote " << a.output << std::endl;
  nlohmann::json j = {{"images", images.size()},
                      {"descriptors", descriptors},
                      {"nodes", voc->num_nodes()},
                      {"words", voc->num_words()},
                      {"k", voc->k()},
                      {"L", voc->L()},
                      {"stop_reason", ToString(summary.stop)},
                      {"extract_time_s", extract_s},
                      {"train_time_s", summary.time_s},
                      {"output", a.output}};
  if (Status st = vision_cmd::WriteJson(j, a.json); !st.ok()) return Fail(cmd, st.ToString());
  return 0;
}

std::function<int()> Setup(CLI::App& sub) {
  sub.require_subcommand(1);
  auto train = std::make_shared<TrainArgs>();
  CLI::App* t = sub.add_subcommand("train", "Train a vocabulary on the images of folders");
  t->add_option("IMAGE_DIR", train->dirs, "folders of training images")->required();
  t->add_option("-o,--output", train->output, "output vocabulary (Chorus binary)")->required();
  t->add_option("--k", train->train.k, "branching factor")->capture_default_str();
  t->add_option("--L", train->train.L, "depth levels")->capture_default_str();
  t->add_option("--seed", train->train.seed, "k-means++ seed")->capture_default_str();
  t->add_option("--weighting", train->weighting, "tf-idf|tf|idf|binary")->capture_default_str();
  t->add_option("--json", train->json, "write the summary as JSON");
  vision_cmd::AddOrbFlags(*t, &train->orb, &train->no_bucketing);

  struct ImportArgs {
    std::string input, output, json;
  };
  auto imp = std::make_shared<ImportArgs>();
  CLI::App* i = sub.add_subcommand("import", "Convert a DBoW2 vocabulary (YAML/.yml.gz or text)");
  i->add_option("INPUT", imp->input, "DBoW2 vocabulary")->required();
  i->add_option("-o,--output", imp->output, "output vocabulary (Chorus binary)")->required();
  i->add_option("--json", imp->json, "write the summary as JSON");

  auto exp = std::make_shared<ImportArgs>();
  CLI::App* x = sub.add_subcommand(
      "export", "Write a vocabulary in DBoW2's YAML (.yml/.yml.gz) or text (.txt) format");
  x->add_option("VOCAB", exp->input, "vocabulary (any supported format)")->required();
  x->add_option("-o,--output", exp->output, "OUT.yml, OUT.yml.gz or OUT.txt")->required();
  x->add_option("--json", exp->json, "write the summary as JSON");

  auto info = std::make_shared<ImportArgs>();
  CLI::App* n = sub.add_subcommand("info", "Describe a vocabulary");
  n->add_option("VOCAB", info->input, "vocabulary (Chorus, DBoW2 YAML or text)")->required();
  n->add_option("--json", info->json, "write the summary as JSON");

  return [train, imp, exp, info, t, i, x]() -> int {
    if (t->parsed()) return RunTrain(*train);
    const bool importing = i->parsed(), exporting = x->parsed();
    const std::string cmd = importing ? "vocab import" : exporting ? "vocab export" : "vocab info";
    const ImportArgs& a = importing ? *imp : exporting ? *exp : *info;
    Timer timer;
    VocabularyFormat format;
    auto voc = Vocabulary::Load(a.input, &format);
    if (!voc.ok()) return Fail(cmd, voc.status().ToString());
    const double load_s = timer.ElapsedSeconds();
    std::cout << a.input << " (" << ToString(format) << ", loaded in " << load_s
              << " s): " << voc->Describe() << std::endl;
    if (importing || exporting) {
      const bool text =
          a.output.size() >= 4 && (a.output.ends_with(".txt") || a.output.ends_with(".txt.gz"));
      const Status st = importing ? voc->Save(a.output)
                        : text    ? voc->SaveDbow2Text(a.output)
                                  : voc->SaveDbow2Yaml(a.output);
      if (!st.ok()) return Fail(cmd, st.ToString());
      std::cout << "wrote " << a.output << std::endl;
    }
    nlohmann::json j = {{"input", a.input},
                        {"format", ToString(format)},
                        {"k", voc->k()},
                        {"L", voc->L()},
                        {"nodes", voc->num_nodes()},
                        {"words", voc->num_words()},
                        {"weighting", ToString(voc->weighting())},
                        {"load_time_s", load_s}};
    if (importing || exporting) j["output"] = a.output;
    if (Status st = vision_cmd::WriteJson(j, a.json); !st.ok()) return Fail(cmd, st.ToString());
    return 0;
  };
}

CHORUS_REGISTER_COMMAND(kVocab, "vocab", "Bag-of-words vocabularies: train, import, info", Setup);

}  // namespace
}  // namespace chorus::app
