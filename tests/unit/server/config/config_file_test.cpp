// Saving the running parameters to the configuration file (server/config/config_file.hpp): values
// edited in place (comments and layout kept), validated by the loader before anything is written,
// a bounded set of backups, atomic replacement, and the failures (invalid value, read-only file or
// directory) that must change nothing.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "controllers/registry/algorithm_registry.hpp"
#include "server/config/config_file.hpp"

namespace fs = std::filesystem;
using namespace otolith;
using namespace otolith::server;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
void write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

struct TempDir {
  fs::path path;
  TempDir() {
    char name[] = "/tmp/otolith-config-file-XXXXXX";
    path = ::mkdtemp(name);
  }
  ~TempDir() {
    ::chmod(path.c_str(), 0755);
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// `running` with one algorithm's parameters overridden (validated like a PUT).
ServerConfig with(ServerConfig running, const std::string& algorithm,
                  const std::map<std::string, ParameterValue>& changes) {
  auto values = running.algorithm_parameters.at(algorithm).all();
  for (const auto& [k, v] : changes) values[k] = v;
  running.algorithm_parameters.insert_or_assign(
      algorithm, ParameterValues::resolve(cueing::make_algorithm(algorithm)->parameter_specs(), values));
  return running;
}
ParameterValue numbers(std::vector<double> v) {
  return {std::move(v), ""};
}
ParameterValue choice(std::string c) {
  return {{}, std::move(c)};
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The number of entries in `dir` whose name starts with `prefix`.
std::size_t count_prefixed(const fs::path& dir, const std::string& prefix) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().rfind(prefix, 0) == 0;
  return n;
}

// Runs `fn` as the unprivileged user nobody in a child process (the tests run as root here, and
// root ignores permission bits); returns the child's message ("" = fn returned normally).
std::string as_nobody(const std::function<void()>& fn) {
  int fds[2];
  if (::pipe(fds) != 0) return "pipe failed";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    std::string message;
    if (::getuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) message = "setuid failed";
    if (message.empty()) {
      try {
        fn();
      } catch (const std::exception& e) {
        message = std::string("threw: ") + e.what();
      }
    }
    if (!message.empty() && ::write(fds[1], message.data(), message.size()) < 0) _exit(2);
    _exit(0);
  }
  ::close(fds[1]);
  std::string out;
  char buffer[512];
  for (ssize_t n; (n = ::read(fds[0], buffer, sizeof buffer)) > 0;) out.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return out;
}

}  // namespace

TEST(YamlEdit, ReplacesOnlyTheValuesTextAndInsertsWhatTheFileDoesNotName) {
  const std::string text =
      "# top comment\n"
      "algorithm: classical   # active\n"
      "algorithms:\n"
      "  classical:\n"
      "    translation_scale: [0.4, 0.4, 0.4]   # per axis\n"
      "    tilt_tracking_gain_1_s: 5.0\n"
      "    # a comment between\n"
      "    tilt_scale:\n"
      "      - 0.6\n"
      "      - 0.6\n"
      "  mpc:\n"
      "    weights_preset: \"custom\"\n"
      "    profile:\n"
      "other: 1\n";
  const std::string out = edit_yaml_values(text, {{{"algorithms", "classical", "translation_scale"}, "[0.3, 0.4, 0.4]"},
                                                  {{"algorithms", "classical", "tilt_tracking_gain_1_s"}, "7"},
                                                  {{"algorithms", "classical", "tilt_scale"}, "[0.5, 0.7]"},
                                                  {{"algorithms", "mpc", "weights_preset"}, "platform"},
                                                  {{"algorithms", "mpc", "profile"}, "thesis"},
                                                  {{"algorithms", "classical", "rotation_scale"}, "[0.5, 0.5, 0.5]"},
                                                  {{"algorithms", "adaptive", "yaw_washout_1_s"}, "0.25"},
                                                  {{"loop", "rate_hz"}, "200"}});
  EXPECT_EQ(out,
            "# top comment\n"
            "algorithm: classical   # active\n"
            "algorithms:\n"
            "  classical:\n"
            "    translation_scale: [0.3, 0.4, 0.4]   # per axis\n"
            "    tilt_tracking_gain_1_s: 7\n"
            "    # a comment between\n"
            "    tilt_scale:\n"
            "      - 0.5\n"
            "      - 0.7\n"
            "    rotation_scale: [0.5, 0.5, 0.5]\n"
            "  mpc:\n"
            "    weights_preset: platform\n"
            "    profile: thesis\n"
            "  adaptive:\n"
            "    yaw_washout_1_s: 0.25\n"
            "other: 1\n"
            "loop:\n"
            "  rate_hz: 200\n");
  // An empty file gets the whole path; a block list cannot change its length in place.
  EXPECT_EQ(edit_yaml_values("", {{{"algorithms", "mpc", "profile"}, "thesis"}}),
            "algorithms:\n  mpc:\n    profile: thesis\n");
  EXPECT_THROW(edit_yaml_values(text, {{{"algorithms", "classical", "tilt_scale"}, "[1, 2, 3]"}}), ConfigFileError);
  EXPECT_THROW(edit_yaml_values("algorithms: {classical: {tilt_scale: [1, 1]}}\n",
                                {{{"algorithms", "classical", "tilt_scale"}, "[1, 2]"}}),
               ConfigFileError);
}

TEST(YamlEdit, NumbersAreWrittenInTheirShortestExactForm) {
  const auto spec = vector_parameter("v", {0.0, 0.0, 0.0, 0.0}, -1e9, 1e9, "-", "");
  EXPECT_EQ(yaml_value_text(spec, numbers({0.1, 811.35, 1e-9, -2.0})), "[0.1, 811.35, 1e-09, -2]");
  const double third = 1.0 / 3.0;
  const std::string t = yaml_value_text(number_parameter("n", 0, -1, 1, "-", ""), numbers({third}));
  EXPECT_EQ(std::strtod(t.c_str(), nullptr), third) << t;
  EXPECT_EQ(yaml_value_text(choice_parameter("c", {"a", "b"}, ""), choice("platform-rate")), "platform-rate");
  EXPECT_EQ(yaml_value_text(choice_parameter("c", {"a", "b"}, ""), choice("yes")), "\"yes\"");  // not a boolean
}

TEST(ConfigSave, TheDocumentedFileChangesOnlyInTheEditedValuesAndTheOldOneIsKept) {
  TempDir dir;
  const fs::path file = dir.path / "otolith.yaml";
  const std::string original = read(fs::path(OTOLITH_SOURCE_DIR) / "config/otolith.yaml");
  ASSERT_FALSE(original.empty());
  write(file, original);
  fs::copy_file(fs::path(OTOLITH_SOURCE_DIR) / "config/dds-same-host-shm.xml",
                dir.path / "dds-same-host-shm.xml");  // it names it
  ServerConfig running = load_config(file.string());
  running = with(running, "classical", {{"translation_scale", numbers({0.3, 0.4, 0.4})}});
  running = with(running, "mpc", {{"weights_preset", choice("platform")}});

  const ConfigSaveResult saved = save_parameters_to_file(file.string(), running);
  EXPECT_EQ(saved.changed,
            (std::vector<std::string>{"algorithms.classical.translation_scale", "algorithms.mpc.weights_preset"}));
  // Expected text derived from the original by replacing exactly the two values.
  std::string expected = replaced(original, "translation_scale: [0.4, 0.4, 0.4]", "translation_scale: [0.3, 0.4, 0.4]");
  expected = replaced(expected, "weights_preset: custom", "weights_preset: platform");
  EXPECT_EQ(read(file), expected);
  ASSERT_FALSE(saved.backup.empty());
  EXPECT_EQ(read(saved.backup), original);
  EXPECT_EQ(fs::path(saved.backup).filename().string().rfind("otolith.yaml.bak-", 0), 0u);
  EXPECT_EQ(count_prefixed(dir.path, "otolith.yaml.tmp"), 0u);
  const ServerConfig reread = load_config(file.string());
  EXPECT_EQ(reread.algorithm_parameters.at("classical").vector("translation_scale"),
            (std::vector<double>{0.3, 0.4, 0.4}));
  EXPECT_EQ(reread.algorithm_parameters.at("mpc").choice("weights_preset"), "platform");

  // Nothing more to save: nothing written, no new backup.
  const ConfigSaveResult again = save_parameters_to_file(file.string(), running);
  EXPECT_TRUE(again.changed.empty());
  EXPECT_TRUE(again.backup.empty());
  EXPECT_EQ(config_backups(file.string()).size(), 1u);

  // Restoring the backup gives the original back byte for byte (and keeps the saved one).
  const std::string kept = restore_config_backup(file.string(), "");
  EXPECT_EQ(read(file), original);
  EXPECT_EQ(read(kept), expected);
}

TEST(ConfigSave, AFileThatWouldNotLoadIsNeverWrittenAndTheErrorNamesTheField) {
  TempDir dir;
  const fs::path file = dir.path / "otolith.yaml";
  const std::string good = "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: 5.0  # 1/s\n";
  write(file, good);
  // An invalid value: the loader's error, with the field; the file byte-identical, no backup.
  try {
    replace_config_file(file.string(), "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: 1000\n");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "algorithms.classical.tilt_tracking_gain_1_s");
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(read(file), good);
  EXPECT_TRUE(config_backups(file.string()).empty());
  // A file broken by hand since start-up: a save refuses to build on it.
  const std::string broken = "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: fast\n";
  write(file, broken);
  const ServerConfig running = with(default_config(), "classical", {{"tilt_scale", numbers({0.5, 0.5})}});
  try {
    save_parameters_to_file(file.string(), running);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "algorithms.classical.tilt_tracking_gain_1_s");
  }
  EXPECT_EQ(read(file), broken);
  EXPECT_TRUE(config_backups(file.string()).empty());
  // No file at all (started on the defaults).
  EXPECT_THROW(save_parameters_to_file("", running), ConfigFileError);
  // A backup that does not load is not restored.
  write(dir.path / "otolith.yaml.bak-20261218-000000", broken);
  write(file, good);
  EXPECT_THROW(restore_config_backup(file.string(), "otolith.yaml.bak-20261218-000000"), ConfigError);
  EXPECT_EQ(read(file), good);
  EXPECT_THROW(restore_config_backup(file.string(), "../../etc/passwd"), ConfigFileError);
}

TEST(ConfigSave, AReadOnlyFileOrDirectoryChangesNothingAndSaysWhy) {
  TempDir dir;
  const fs::path file = dir.path / "otolith.yaml";
  const std::string good = "algorithms:\n  classical:\n    tilt_scale: [0.6, 0.6]\n";
  write(file, good);
  const ServerConfig running = with(load_config(file.string()), "classical", {{"tilt_scale", numbers({0.5, 0.5})}});
  // The file read-only (its directory writable): refused, named.
  ::chown(dir.path.c_str(), 65534, 65534);
  ::chmod(file.c_str(), 0444);
  std::string message = as_nobody([&] { save_parameters_to_file(file.string(), running); });
  EXPECT_NE(message.find("is not writable"), std::string::npos) << message;
  EXPECT_NE(message.find(file.string()), std::string::npos) << message;
  EXPECT_EQ(read(file), good);
  EXPECT_EQ(count_prefixed(dir.path, "otolith.yaml."), 0u);
  // The file writable but its directory not (no backup and no atomic rename possible): refused.
  ::chmod(file.c_str(), 0666);
  ::chmod(dir.path.c_str(), 0555);
  message = as_nobody([&] { save_parameters_to_file(file.string(), running); });
  EXPECT_NE(message.find("directory " + dir.path.string() + " is not writable"), std::string::npos) << message;
  EXPECT_EQ(read(file), good);
  EXPECT_EQ(count_prefixed(dir.path, "otolith.yaml."), 0u);
  // Both writable: saved (the check above was the permissions, not something else).
  ::chmod(dir.path.c_str(), 0755);
  message = as_nobody([&] { save_parameters_to_file(file.string(), running); });
  EXPECT_EQ(message, "");
  EXPECT_EQ(read(file), "algorithms:\n  classical:\n    tilt_scale: {roll: 0.5, pitch: 0.5}\n");  // by name
  struct stat st {};
  ::stat(file.c_str(), &st);
  EXPECT_EQ(st.st_mode & 0777, 0666u);  // the old file's permission bits
}

// Issue 27: a tilt pair whose order changed is saved by element name, so that the next start reads it
// (a list of unequal values would be refused) and a person reading the file sees which is which.
TEST(ConfigSave, ATiltPairIsSavedByNameAndReadsBack) {
  TempDir dir;
  const fs::path file = dir.path / "otolith.yaml";
  write(file, "algorithms:\n  classical:\n    tilt_scale: [0.6, 0.6]\n");
  const ServerConfig running = with(load_config(file.string()), "classical", {{"tilt_scale", numbers({0.5, 0.7})}});
  save_parameters_to_file(file.string(), running);
  EXPECT_EQ(read(file), "algorithms:\n  classical:\n    tilt_scale: {roll: 0.5, pitch: 0.7}\n");
  EXPECT_EQ(load_config(file.string()).algorithm_parameters.at("classical").vector("tilt_scale"),
            (std::vector<double>{0.5, 0.7}));
}

TEST(ConfigSave, BackupsAreBoundedNewestFirstAndASymlinkIsFollowed) {
  TempDir dir;
  const fs::path real = dir.path / "real.yaml";
  const fs::path link = dir.path / "otolith.yaml";
  write(real, "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: 1\n");
  fs::create_symlink(real, link);
  for (int i = 2; i <= 6; ++i)
    replace_config_file(link.string(),
                        "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: " + std::to_string(i) + "\n", 3);
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(read(real), "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: 6\n");
  const auto backups = config_backups(link.string());
  ASSERT_EQ(backups.size(), 3u);
  // Newest first: the files before the last three saves (5, 4, 3).
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(read(backups[static_cast<std::size_t>(k)].path),
              "algorithms:\n  classical:\n    tilt_tracking_gain_1_s: " + std::to_string(5 - k) + "\n");
  EXPECT_EQ(backups[0].name.rfind("real.yaml.bak-", 0), 0u);
}
