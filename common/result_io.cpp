#include "common/result_io.hpp"

#include <unistd.h>
#include <fcntl.h>
#include <omp.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <thread>

#include "git_info.hpp"

#ifndef SPHBENCH_BUILD_TYPE
#define SPHBENCH_BUILD_TYPE "unknown"
#endif
#ifndef SPHBENCH_CXX_FLAGS
#define SPHBENCH_CXX_FLAGS ""
#endif

namespace sph {

namespace fs = std::filesystem;

static void make_parent(const std::string& path, const std::string& what) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw InputError(path, "", what + ": cannot create folder " + parent.string() + ": " + ec.message());
}

void check_writable(const std::string& path, const std::string& what) {
  if (path.empty()) throw InputError(what, "", "expected a file path, got an empty one");
  if (fs::is_directory(path)) throw InputError(path, "", what + ": is a directory, expected a file path");
  const fs::path parent = fs::path(path).parent_path();
  // Find the nearest existing ancestor and test that it is a writable folder.
  fs::path p = parent.empty() ? fs::path(".") : parent;
  while (!p.empty() && !fs::exists(p)) p = p.parent_path();
  if (p.empty()) p = ".";
  if (!fs::is_directory(p)) throw InputError(path, "", what + ": " + p.string() + " is not a folder");
  // access() says yes to root everywhere: create (and remove) a probe file instead.
  const std::string probe = (p / (".sphbench-probe." + std::to_string(::getpid()))).string();
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) throw InputError(path, "", what + ": folder " + p.string() + " is not writable: " + std::strerror(errno));
  ::close(fd);
  ::unlink(probe.c_str());
}

void write_file_atomic(const std::string& path, const std::string& text) {
  make_parent(path, "output");
  // <path>.tmp.<host>.<pid>: unique among concurrent writers on several hosts of a shared file
  // system, and a later run can tell whether its writer still lives (matrix.cpp cleans up).
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  const std::string tmp = path + ".tmp." + host + "." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw InputError(path, "", std::string("cannot write: ") + std::strerror(errno));
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError(path, "", std::string("cannot write: ") + std::strerror(err));
    }
    done += size_t(w);
  }
  ::fsync(fd);
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError(path, "", std::string("cannot rename into place: ") + std::strerror(err));
  }
}

void write_json_atomic(const std::string& path, const Json& j) { write_file_atomic(path, j.dump(1) + "\n"); }

std::string utc_now_iso() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

static std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      auto c = line.find(':');
      if (c != std::string::npos) return line.substr(c + 2);
    }
  return "unknown";
}

Json run_context(int threads) {
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  Json c;
  c["git_commit"] = SPHBENCH_GIT_COMMIT;
  c["build_type"] = SPHBENCH_BUILD_TYPE;
  c["compiler"] = std::string("g++ ") + __VERSION__;
  c["flags"] = SPHBENCH_CXX_FLAGS;
  c["real"] = real_name;
  c["cpu"] = cpu_model();
  c["hardware_threads"] = std::thread::hardware_concurrency();
  c["threads"] = threads;
  c["host"] = host;
  c["start_time"] = utc_now_iso();
  return c;
}

}  // namespace sph
