// One-way LCM latency of joint_targets_t from one process to another.
//
//   hexapod-lcm-latency --role receive --lcm-url URL --count N
//   hexapod-lcm-latency --role send    --lcm-url URL --count N --rate HZ
//
// The sender stamps each message's t with CLOCK_MONOTONIC (shared by every
// process on a host); the receiver subtracts it from its own receive time. The
// receiver also times encode and decode alone, so the figure splits into
// encoding against transport. It prints one JSON line.
#include <lcm/lcm-cpp.hpp>

#include <hexapod/joint_targets_t.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "hexapod/periodic_loop.hpp"

namespace {

constexpr const char* kChannel = "HEXAPOD_LATENCY_PROBE";

struct Args {
  std::string role, url;
  long count = 10000;
  double rate_hz = 1000;
};

[[noreturn]] void usage(int code) {
  std::fprintf(code ? stderr : stdout,
               "usage: hexapod-lcm-latency --role send|receive [--lcm-url URL] [--count N] [--rate HZ]\n"
               "Measures the one-way latency of joint_targets_t between two processes on one host.\n");
  std::exit(code);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") usage(0);
    if (i + 1 >= argc) usage(2);
    const std::string v = argv[++i];
    if (flag == "--role") a.role = v;
    else if (flag == "--lcm-url") a.url = v;
    else if (flag == "--count") a.count = std::atol(v.c_str());
    else if (flag == "--rate") a.rate_hz = std::atof(v.c_str());
    else usage(2);
  }
  if ((a.role != "send" && a.role != "receive") || a.count <= 0 || a.rate_hz <= 0) usage(2);
  return a;
}

int64_t percentile(std::vector<int64_t>& v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}

class Receiver {
 public:
  explicit Receiver(long count) { latency_ns.reserve(static_cast<std::size_t>(count)); }
  void onMessage(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    const int64_t now = hexapod::monotonicNs();
    hexapod::joint_targets_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (msg.seq < 0) {
      done = true;  // the sender's end marker
      return;
    }
    latency_ns.push_back(now - static_cast<int64_t>(msg.t));
  }
  std::vector<int64_t> latency_ns;
  bool done = false;
};

int receive(const Args& a, lcm::LCM& lcm) {
  Receiver r(a.count);
  lcm.subscribe(kChannel, &Receiver::onMessage, &r);
  std::printf("ready\n");
  std::fflush(stdout);
  const int64_t give_up = hexapod::monotonicNs() + static_cast<int64_t>((a.count / a.rate_hz + 30) * 1e9);
  while (!r.done && static_cast<long>(r.latency_ns.size()) < a.count && hexapod::monotonicNs() < give_up) {
    lcm.handleTimeout(100);
  }
  // Encoding and decoding alone, for the split.
  hexapod::joint_targets_t msg{};
  std::vector<uint8_t> buf(static_cast<std::size_t>(msg.getEncodedSize()));
  const int reps = 100000;
  int64_t t0 = hexapod::monotonicNs();
  for (int i = 0; i < reps; ++i) {
    msg.seq = i;
    msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
  }
  const double encode_ns = static_cast<double>(hexapod::monotonicNs() - t0) / reps;
  t0 = hexapod::monotonicNs();
  for (int i = 0; i < reps; ++i) msg.decode(buf.data(), 0, static_cast<int>(buf.size()));
  const double decode_ns = static_cast<double>(hexapod::monotonicNs() - t0) / reps;
  const long received = static_cast<long>(r.latency_ns.size());
  std::vector<int64_t> v = r.latency_ns;
  std::sort(v.begin(), v.end());
  const double p50 = percentile(v, 0.5) / 1e3, p99 = percentile(v, 0.99) / 1e3;
  std::printf("{\"received\": %ld, \"sent\": %ld, \"p50_us\": %.1f, \"p99_us\": %.1f, \"max_us\": %.1f, "
              "\"encode_ns\": %.0f, \"decode_ns\": %.0f}\n",
              received, a.count, p50, p99, v.empty() ? 0.0 : v.back() / 1e3, encode_ns, decode_ns);
  return received == a.count ? 0 : 1;
}

int send(const Args& a, lcm::LCM& lcm) {
  hexapod::joint_targets_t msg{};
  std::vector<uint8_t> buf(static_cast<std::size_t>(msg.getEncodedSize()));
  hexapod::PeriodicClock clock(static_cast<int64_t>(1e9 / a.rate_hz));
  clock.start();
  for (long i = 0; i <= a.count; ++i) {
    clock.waitNext();
    msg.seq = i < a.count ? i : -1;
    msg.t = static_cast<double>(hexapod::monotonicNs());
    msg.encode(buf.data(), 0, static_cast<int>(buf.size()));
    lcm_publish(lcm.getUnderlyingLCM(), kChannel, buf.data(), static_cast<unsigned>(buf.size()));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  // Like the controller and the simulator, ask for real-time priority; where
  // refused the figure is what a normal process gets.
  std::fprintf(stderr, "hexapod-lcm-latency (%s): %s\n", a.role.c_str(), hexapod::requestRealtime(70).c_str());
  lcm::LCM lcm(a.url);
  if (!lcm.good()) {
    std::fprintf(stderr, "hexapod-lcm-latency: cannot open LCM on '%s'\n", a.url.c_str());
    return 1;
  }
  return a.role == "send" ? send(a, lcm) : receive(a, lcm);
}
