// The `hoverlab tune` pipeline (cli/tune_command.h) called directly: it adds
// to an existing gains.json of the same airframe and refuses another's.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli/tune_command.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "model/airframe_loader.h"

namespace hoverlab::cli {
namespace {

// `tune -o FILE` adds pid_tuned to an existing gains.json of the same
// airframe and loop rate and keeps the rest; another airframe's file is
// refused before Ipopt runs, naming the key, and left as it was.
TEST(TuneGainsFile, AddsToAnExistingGainsFileAndRefusesAForeignOne) {
  const std::string dir = ::testing::TempDir();
  const std::string path = dir + "/hoverlab_tune_merge.json";
  const model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  nlohmann::json existing = design::GainsJson(design::DesignHoverControllers(airframe, {}), airframe);
  existing["controllers"]["pd"]["note"] = "kept";
  WriteFileAtomic(path, existing.dump(2));
  std::ostringstream summary;
  TuneGainsFile("airframes/dji-f450.toml", "", path, summary);
  const nlohmann::json merged = nlohmann::json::parse(ReadFile(path));
  EXPECT_EQ(merged["controllers"]["pd"]["note"], "kept");
  EXPECT_TRUE(merged["controllers"].contains("pid_tuned"));

  existing["airframe_sha256"] = std::string(64, '0');
  const std::string foreign = existing.dump(2);
  WriteFileAtomic(path, foreign);
  try {
    TuneGainsFile("airframes/dji-f450.toml", "", path, summary);
    FAIL() << "a gains file of another airframe was overwritten";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "airframe_sha256");
    EXPECT_EQ(e.file(), path);
  }
  EXPECT_EQ(ReadFile(path), foreign);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace hoverlab::cli
