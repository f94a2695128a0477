// server/files: a directory used only relative to itself never follows a link planted in it, and a
// bounded read never blocks or runs away (issue 26).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "server/files/atomic_file.hpp"
#include "server/files/directory.hpp"
#include "tests/common/scratch_path.hpp"

using namespace otolith::server;
namespace fs = std::filesystem;

namespace {
std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
std::string fresh(const std::string& name) {
  const std::string dir = otolith::testing::scratch_path(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  ::chmod(dir.c_str(), 0755);
  return dir;
}
}  // namespace

TEST(Directory, ALinkPlantedInsideIsNeverFollowed) {
  const std::string dir = fresh("links"), victim = fresh("outside") + "/victim";
  std::ofstream(victim) << "precious";
  fs::create_symlink(victim, dir + "/a.csv");
  fs::create_symlink(victim, dir + "/b.json.tmp");
  files::Directory d;
  ASSERT_EQ(d.open(dir), "");
  // opening, reading, creating and atomically writing through either name leave the victim alone
  EXPECT_LT(d.open_file("a.csv", O_RDWR), 0);
  EXPECT_EQ(errno, ELOOP);
  EXPECT_LT(d.open_regular("a.csv", O_RDWR), 0);
  EXPECT_LT(d.create_file("a.csv", 0644), 0);
  std::string text;
  EXPECT_EQ(d.read("a.csv", 1000, text), "is a symbolic link");
  EXPECT_EQ(d.write_atomically("b.json", "{}", 0644, ".tmp"), "");
  EXPECT_EQ(read(victim), "precious");
  EXPECT_EQ(read(dir + "/b.json"), "{}");
  EXPECT_FALSE(fs::exists(fs::symlink_status(dir + "/b.json.tmp")));
  // the listing says what each entry is, without following
  bool link_seen = false;
  for (const auto& e : d.list())
    if (e.name == "a.csv") link_seen = e.symlink && !e.regular;
  EXPECT_TRUE(link_seen);
  // and a path-based atomic write does the same with its directory
  fs::create_symlink(victim, dir + "/c.yaml.tmp-save");
  EXPECT_EQ(files::write_atomically(dir + "/c.yaml", "x: 1\n", 0600, ".tmp-save"), "");
  EXPECT_EQ(read(victim), "precious");
}

TEST(Directory, OnlyADirectoryOfTheServersOwnIsPrivate) {
  const std::string dir = fresh("private");
  files::Directory d;
  ASSERT_EQ(d.open(dir), "");
  EXPECT_EQ(d.private_problem(), "");
  ::chmod(dir.c_str(), 0775);
  EXPECT_NE(d.private_problem().find("writable by its group"), std::string::npos);
  ::chmod(dir.c_str(), 0757);
  EXPECT_NE(d.private_problem().find("writable by others"), std::string::npos);
  ::chmod(dir.c_str(), 0755);
  if (::geteuid() == 0) {  // only root can give it away
    ASSERT_EQ(::chown(dir.c_str(), 65534, 65534), 0);
    EXPECT_NE(d.private_problem().find("owned by uid 65534"), std::string::npos);
  }
  const std::string link = dir + "-link";
  fs::remove(link);
  fs::create_symlink(dir, link);
  files::Directory l;
  EXPECT_NE(l.open(link).find("symbolic link"), std::string::npos);
}

TEST(ReadRegularFile, RefusesWhatIsNotARegularFileOrIsTooLargeWithoutBlocking) {
  const std::string dir = fresh("reads");
  std::string out;
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  EXPECT_EQ(files::read_regular_file(fifo, 1000, out),
            "is not a regular file (a FIFO, socket or device)");  // no writer: it would block
  EXPECT_EQ(files::read_regular_file("/dev/zero", 1000, out), "is not a regular file (a FIFO, socket or device)");
  fs::create_symlink("/dev/zero", dir + "/zero");
  EXPECT_EQ(files::read_regular_file(dir + "/zero", 1000, out), "is not a regular file (a FIFO, socket or device)");
  EXPECT_EQ(files::read_regular_file(dir, 1000, out), "is a directory, not a file");
  EXPECT_EQ(files::read_regular_file(dir + "/none", 1000, out), "no such file");
  std::ofstream(dir + "/big") << std::string(5000, 'x');
  EXPECT_EQ(files::read_regular_file(dir + "/big", 4999, out), "larger than 4999 bytes");
  EXPECT_EQ(files::read_regular_file(dir + "/big", 5000, out), "");
  EXPECT_EQ(out.size(), 5000u);
  EXPECT_EQ(files::size_text(4u << 20), "4 MiB");
}
