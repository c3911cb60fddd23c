// SimDrives: the threads and sockets around the drive models (sim_drives_models.hpp).
#include <linux/can/error.h>
#include <modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <sstream>
#include <thread>

#include "armeye/drivers/can_bus.hpp"
#include "armeye/drivers/can_virtual.hpp"
#include "armeye/drivers/joints_sim.hpp"
#include "sim_drives_models.hpp"

namespace armeye {

struct SimDrives::Impl {
  BusConfig config;
  SimDrivesOptions options;
  std::string can_interface, modbus_tcp, control_path;
  std::unique_ptr<VirtualCanHub> hub;
  std::unique_ptr<CanBus> can;
  modbus_t* mb = nullptr;
  int mb_listen = -1;
  int control_fd = -1;
  std::atomic<bool> stop{false};
  std::thread can_thread, modbus_thread, control_thread;
  std::int64_t start_ns = 0;

  mutable std::mutex mu;  // guards the models below
  std::vector<sim::CanopenDrive> drives;
  std::vector<sim::ModbusServo> servos;
  bool estop = false;
  /// bus_off: the bus is silent; the error frames announcing the change wait in can_errors.
  bool bus_off = false;
  std::vector<can::Frame> can_errors;
  std::vector<bool> timed_fired;

  ~Impl() {
    stop = true;
    for (std::thread* t : {&can_thread, &modbus_thread, &control_thread}) {
      if (t->joinable()) t->join();
    }
    if (mb_listen >= 0) close(mb_listen);
    if (mb) modbus_free(mb);
    if (control_fd >= 0) {
      close(control_fd);
      unlink(control_path.c_str());
    }
  }

  double Now() const { return double(MonotonicNowNs() - start_ns) * 1e-9; }

  sim::FaultState* FaultsOf(const std::string& joint) {
    for (auto& d : drives) {
      if (d.joint() == joint) return &d.faults;
    }
    for (auto& s : servos) {
      if (s.joint() == joint) return &s.faults;
    }
    return nullptr;
  }

  Status Inject(const SimFault& f) {
    std::lock_guard<std::mutex> lock(mu);
    if (f.type == SimFault::Type::kEstop) {
      estop = true;
      for (auto& d : drives) d.faults.pending_fault_code = 0x9000;
      return Status::Ok();
    }
    if (f.type == SimFault::Type::kBusOff) {
      if (!can) return Status::Error("sim drives: bus_off needs a CAN bus");
      if (!bus_off) can_errors.push_back(ErrorFrame(CAN_ERR_BUSOFF));
      bus_off = true;
      return Status::Ok();
    }
    sim::FaultState* fs = FaultsOf(f.joint);
    if (!fs) return Status::Error("sim drives: fault for unknown joint '" + f.joint + "'");
    const bool on_can = std::any_of(drives.begin(), drives.end(), [&](const sim::CanopenDrive& d) {
      return d.joint() == f.joint;
    });
    switch (f.type) {
      case SimFault::Type::kDropFrames:
        fs->drop_rate = f.rate;
        break;
      case SimFault::Type::kSilentHeartbeat:
        if (!on_can)
          return Status::Error("sim drives: silent_heartbeat needs a CAN joint, '" + f.joint +
                               "' is on Modbus");
        fs->silent_heartbeat = true;
        break;
      case SimFault::Type::kEmcy:
        fs->pending_fault_code = f.code;
        break;
      case SimFault::Type::kModbusTimeout:
        if (on_can)
          return Status::Error("sim drives: modbus_timeout needs a Modbus joint, '" + f.joint +
                               "' is on CAN");
        fs->modbus_timeout = true;
        break;
      case SimFault::Type::kStuckEncoder:
        fs->stuck_encoder = true;
        break;
      case SimFault::Type::kCorruptFrames:
        fs->corrupt_rate = f.rate;
        break;
      case SimFault::Type::kEstop:
      case SimFault::Type::kBusOff:
        break;
    }
    return Status::Ok();
  }

  /// A SocketCAN error frame of class `error_class` (linux/can/error.h), as a controller
  /// reports it to every node.
  static can::Frame ErrorFrame(std::uint32_t error_class) {
    can::Frame f;
    f.error = true;
    f.id = error_class;
    f.dlc = 8;
    return f;
  }

  /// Scrambles a frame as a faulty transceiver or gateway would: a length the message does not
  /// have and random bytes (the node id stays, so the master knows whose frame is broken).
  static void Corrupt(can::Frame* f, std::mt19937_64& rng) {
    const int dlc = f->dlc;
    f->dlc = static_cast<std::uint8_t>(
        dlc == 0 ? 1 : std::uniform_int_distribution<int>(0, dlc - 1)(rng));
    for (std::uint8_t& b : f->data) b = static_cast<std::uint8_t>(rng());
    for (std::size_t i = f->dlc; i < f->data.size(); ++i) f->data[i] = 0;
  }

  void Clear() {
    std::lock_guard<std::mutex> lock(mu);
    estop = false;
    if (bus_off) can_errors.push_back(ErrorFrame(CAN_ERR_RESTARTED));
    bus_off = false;
    for (auto& d : drives) d.faults = sim::FaultState{};
    for (auto& s : servos) s.faults = sim::FaultState{};
  }

  void CanLoop() {
    std::mt19937_64 rng(options.seed);
    std::vector<can::Frame> out;
    std::int64_t last = MonotonicNowNs();
    {
      std::lock_guard<std::mutex> lock(mu);
      for (auto& d : drives) d.Boot(Now(), &out);
    }
    while (!stop) {
      {
        std::lock_guard<std::mutex> lock(mu);
        for (const can::Frame& e : can_errors) can->Send(e);
        can_errors.clear();
        for (can::Frame& f : out) {
          if (bus_off) break;  // a bus-off controller sends nothing
          const std::uint8_t node = static_cast<std::uint8_t>(f.id & 0x7F);
          for (const auto& d : drives) {
            if (d.node() == node && d.faults.corrupt_rate > 0 &&
                std::uniform_real_distribution<double>(0, 1)(rng) < d.faults.corrupt_rate) {
              Corrupt(&f, rng);
            }
          }
          can->Send(f);
        }
      }
      out.clear();
      can::Frame f;
      std::int64_t stamp = 0;
      bool got = false;
      if (Status s = can->Receive(&f, &stamp, &got, 500); !s) {
        timespec ts{0, 1000000};
        nanosleep(&ts, nullptr);  // hub gone: keep stepping, the master will see silence
      }
      std::lock_guard<std::mutex> lock(mu);
      const double now = Now();
      const std::int64_t t = MonotonicNowNs();
      const double dt = double(t - last) * 1e-9;
      last = t;
      // Physics first, so the SYNC answers the state at its arrival.
      for (auto& d : drives) d.Step(now, dt, rng, &out);
      if (got && !bus_off) {
        for (auto& d : drives) d.OnFrame(f, now, rng, &out);
      }
    }
  }

  void ModbusLoop() {
    std::mt19937_64 rng(options.seed + 1);
    std::vector<int> clients;
    int max_reg = 0;
    int max_input = 0;
    const modbus::RegisterMap& map = config.modbus->registers;
    for (int r : {map.control_word, map.target + 1, map.status_word, map.actual_position + 1,
                  map.actual_velocity + 1, map.fault_code}) {
      max_reg = std::max(max_reg, r + 1);
    }
    max_input = std::max(0, config.modbus->estop_discrete_input + 1);
    std::vector<modbus_mapping_t*> maps;
    for (std::size_t i = 0; i < servos.size(); ++i) {
      maps.push_back(modbus_mapping_new(0, max_input, max_reg, 0));
    }
    const int estop_unit = config.modbus->estop_unit_id >= 0
                               ? config.modbus->estop_unit_id
                               : (servos.empty() ? -1 : servos.front().unit());
    // Garbled answers: the real reply goes into a socket pair and is thrown away.
    // Without them (no descriptors left), a garbled answer is not applied either.
    int scratch_pair[2] = {-1, -1};
    modbus_t* scratch = nullptr;
    if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, scratch_pair) == 0) {
      scratch = modbus_new_tcp("127.0.0.1", 0);
      if (scratch) modbus_set_socket(scratch, scratch_pair[0]);
    }
    std::uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
    const int header = modbus_get_header_length(mb);
    std::int64_t last = MonotonicNowNs();
    while (!stop) {
      std::vector<pollfd> fds{{mb_listen, POLLIN, 0}};
      for (int c : clients) fds.push_back({c, POLLIN, 0});
      poll(fds.data(), fds.size(), 1);
      std::lock_guard<std::mutex> lock(mu);
      const std::int64_t t = MonotonicNowNs();
      const double dt = double(t - last) * 1e-9;
      last = t;
      for (auto& s : servos) s.Step(dt, estop);
      if (fds[0].revents & POLLIN) {
        const int c = accept4(mb_listen, nullptr, nullptr, SOCK_CLOEXEC);
        if (c >= 0) clients.push_back(c);
      }
      std::vector<int> gone;
      for (std::size_t i = 1; i < fds.size(); ++i) {
        if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        modbus_set_socket(mb, fds[i].fd);
        const int n = modbus_receive(mb, query);
        if (n <= 0) {
          if (n < 0) gone.push_back(fds[i].fd);
          continue;
        }
        const int unit = query[header - 1];
        auto it = std::find_if(servos.begin(), servos.end(),
                               [&](const sim::ModbusServo& s) { return s.unit() == unit; });
        if (it == servos.end()) {
          modbus_reply_exception(mb, query, MODBUS_EXCEPTION_GATEWAY_TARGET);
          continue;
        }
        sim::ModbusServo& s = *it;
        if (s.faults.modbus_timeout) continue;  // the servo is silent: the master times out
        if (s.faults.drop_rate > 0 &&
            std::uniform_real_distribution<double>(0, 1)(rng) < s.faults.drop_rate) {
          continue;
        }
        s.NoteTraffic();
        modbus_mapping_t* m = maps[it - servos.begin()];
        s.PublishFeedback(m->tab_registers, static_cast<std::size_t>(m->nb_registers), rng);
        if (unit == estop_unit && config.modbus->estop_discrete_input >= 0) {
          m->tab_input_bits[config.modbus->estop_discrete_input] = estop ? 1 : 0;
        }
        if (s.faults.corrupt_rate > 0 &&
            std::uniform_real_distribution<double>(0, 1)(rng) < s.faults.corrupt_rate) {
          // The request is understood and applied; the answer is garbled on the way back (a
          // reply-sized run of random bytes: wrong transaction id, length, function).
          if (scratch) {
            modbus_reply(scratch, query, n, m);
            std::uint8_t sink[MODBUS_TCP_MAX_ADU_LENGTH];
            while (recv(scratch_pair[1], sink, sizeof sink, MSG_DONTWAIT) > 0) {
            }
          }
          std::uint8_t junk[12];
          for (std::uint8_t& b : junk) b = static_cast<std::uint8_t>(rng());
          if (send(fds[i].fd, junk, sizeof junk, MSG_NOSIGNAL) < 0) gone.push_back(fds[i].fd);
        } else {
          modbus_reply(mb, query, n, m);
        }
        const int fc = query[header];
        if (fc == MODBUS_FC_WRITE_SINGLE_REGISTER || fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS ||
            fc == MODBUS_FC_WRITE_AND_READ_REGISTERS) {
          s.ApplyCommand(m->tab_registers, static_cast<std::size_t>(m->nb_registers));
        }
      }
      for (int g : gone) {
        close(g);
        std::erase(clients, g);
      }
    }
    for (int c : clients) close(c);
    for (modbus_mapping_t* m : maps) modbus_mapping_free(m);
    if (scratch) modbus_free(scratch);
    for (int fd : scratch_pair) {
      if (fd >= 0) close(fd);
    }
  }

  void ControlLoop() {
    while (!stop) {
      // Timed faults.
      const double now = Now();
      for (std::size_t i = 0; i < config.simulation.faults.size(); ++i) {
        const SimFault& f = config.simulation.faults[i];
        if (!timed_fired[i] && f.after_s >= 0 && now >= f.after_s) {
          timed_fired[i] = true;
          Inject(f);
        }
      }
      if (control_fd < 0) {
        timespec ts{0, 5000000};
        nanosleep(&ts, nullptr);
        continue;
      }
      pollfd p{control_fd, POLLIN, 0};
      if (poll(&p, 1, 5) <= 0) continue;
      const int c = accept4(control_fd, nullptr, nullptr, SOCK_CLOEXEC);
      if (c < 0) continue;
      timeval tv{0, 200000};
      setsockopt(c, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      std::string line;
      char buf[256];
      for (;;) {
        const ssize_t n = recv(c, buf, sizeof buf, 0);
        if (n <= 0) break;
        line.append(buf, static_cast<std::size_t>(n));
        if (line.find('\n') != std::string::npos || line.size() > 1024) break;
      }
      if (const auto nl = line.find('\n'); nl != std::string::npos) line.resize(nl);
      const std::string answer = Command(line) + "\n";
      if (send(c, answer.data(), answer.size(), MSG_NOSIGNAL) < 0) {
        // the client went away; nothing to do
      }
      close(c);
    }
  }

  std::string Command(const std::string& line) {
    std::istringstream in(line);
    std::string verb;
    in >> verb;
    if (verb == "clear") {
      Clear();
      return "ok cleared";
    }
    if (verb == "status") {
      std::lock_guard<std::mutex> lock(mu);
      std::ostringstream s;
      s << "ok";
      for (const auto& d : drives) {
        s << " " << d.joint() << "=" << d.axis().position
          << (d.faults.stuck_encoder ? "(stuck)" : "");
      }
      for (const auto& v : servos) s << " " << v.joint() << "=" << v.axis().position;
      if (estop) s << " estop";
      if (hub)
        s << " hub_relayed=" << hub->relayed_frames() << " hub_dropped=" << hub->dropped_frames();
      return s.str();
    }
    if (verb == "fault") {
      std::string type_text, joint;
      in >> type_text;
      SimFault f;
      if (!ParseSimFaultType(type_text, &f.type))
        return "error unknown fault type '" + type_text + "'";
      if (!f.IsBusWide()) {
        in >> joint;
        f.joint = joint;
      }
      std::string arg;
      if (in >> arg) {
        try {
          if (f.type == SimFault::Type::kDropFrames || f.type == SimFault::Type::kCorruptFrames) {
            f.rate = std::stod(arg);
            if (!(f.rate > 0 && f.rate <= 1)) return "error rate must be in (0, 1]";
          }
          if (f.type == SimFault::Type::kEmcy)
            f.code = static_cast<std::uint16_t>(std::stoul(arg, nullptr, 0));
        } catch (const std::exception&) {
          return "error bad argument '" + arg + "'";
        }
      }
      if (Status s = Inject(f); !s) return "error " + s.message();
      return "ok " + type_text + (f.joint.empty() ? "" : " " + f.joint);
    }
    return "error unknown command '" + verb + "' (fault, clear, status)";
  }
};

SimDrives::SimDrives(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SimDrives::~SimDrives() = default;

const std::string& SimDrives::can_interface() const {
  return impl_->can_interface;
}
const std::string& SimDrives::modbus_tcp() const {
  return impl_->modbus_tcp;
}
const std::string& SimDrives::control_socket() const {
  return impl_->control_path;
}
Status SimDrives::InjectFault(const SimFault& f) {
  return impl_->Inject(f);
}
void SimDrives::ClearFaults() {
  impl_->Clear();
}
std::string SimDrives::Command(const std::string& line) {
  return impl_->Command(line);
}

void SimDrives::InjectSignalFaults() {
  for (const SimFault& f : impl_->config.simulation.faults) {
    if (f.on_signal) impl_->Inject(f);
  }
}

std::vector<SimAxisState> SimDrives::Axes() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  std::vector<SimAxisState> out;
  for (const auto& d : impl_->drives) {
    out.push_back({d.joint(), d.axis().position, d.axis().velocity,
                   d.state() == cia402::State::kOperationEnabled,
                   d.state() == cia402::State::kFault});
  }
  for (const auto& s : impl_->servos) {
    out.push_back({s.joint(), s.axis().position, s.axis().velocity, s.torque_on(), s.fault()});
  }
  return out;
}

Status SimDrives::Start(const BusConfig& config, const SimDrivesOptions& options,
                        std::unique_ptr<SimDrives>* out) {
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->options = options;
  impl->start_ns = MonotonicNowNs();
  impl->timed_fired.assign(config.simulation.faults.size(), false);
  for (const JointConfig& j : config.joints) {
    if (j.bus == JointConfig::Bus::kCan) {
      impl->drives.emplace_back(j, config.simulation.noise_counts);
    } else if (config.modbus) {
      impl->servos.emplace_back(j, config.modbus->registers, config.simulation.noise_counts);
    }
  }
  if (!impl->drives.empty()) {
    impl->can_interface =
        options.can_interface.empty() ? config.can->interface : options.can_interface;
    static const std::string kVirtual = "virtual:";
    if (impl->can_interface.rfind(kVirtual, 0) == 0) {
      const std::string path = impl->can_interface.substr(kVirtual.size());
      if (Status s = VirtualCanHub::Start(path, &impl->hub); !s) return s;
    }
    if (Status s = OpenCanBus(impl->can_interface, &impl->can); !s) {
      return Status::Error("sim drives: " + s.message());
    }
  }
  if (!impl->servos.empty()) {
    if (config.modbus->rtu) {
      return Status::Error(
          "sim drives: modbus.rtu is set; the simulated servos serve Modbus TCP only");
    }
    ModbusConfig mc = *config.modbus;
    if (!options.modbus_tcp.empty()) mc.tcp = options.modbus_tcp;
    std::string host;
    int port = 0;
    if (!mc.SplitTcp(&host, &port))
      return Status::Error("sim drives: modbus.tcp '" + mc.tcp + "' is not host:port");
    impl->mb = modbus_new_tcp(host.c_str(), port);
    if (!impl->mb)
      return Status::Error("sim drives: modbus_new_tcp(" + mc.tcp + "): " + modbus_strerror(errno));
    impl->mb_listen = modbus_tcp_listen(impl->mb, 8);
    if (impl->mb_listen < 0) {
      return Status::Error("sim drives: Modbus TCP listen on " + mc.tcp + ": " +
                           modbus_strerror(errno));
    }
    sockaddr_in addr;
    socklen_t len = sizeof addr;
    getsockname(impl->mb_listen, reinterpret_cast<sockaddr*>(&addr), &len);
    impl->modbus_tcp = host + ":" + std::to_string(ntohs(addr.sin_port));
  }
  if (!options.control_socket.empty()) {
    impl->control_path = options.control_socket;
    sockaddr_un addr;
    std::memset(&addr, 0, sizeof addr);
    addr.sun_family = AF_UNIX;
    if (impl->control_path.size() >= sizeof addr.sun_path) {
      return Status::Error("sim drives: control socket path '" + impl->control_path +
                           "' is too long");
    }
    std::memcpy(addr.sun_path, impl->control_path.c_str(), impl->control_path.size() + 1);
    impl->control_fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    unlink(impl->control_path.c_str());
    if (impl->control_fd < 0 ||
        bind(impl->control_fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
        listen(impl->control_fd, 4) != 0) {
      return Status::Error("sim drives: control socket " + impl->control_path + ": " +
                           std::strerror(errno));
    }
  }
  Impl* p = impl.get();
  if (p->can) p->can_thread = std::thread([p] { p->CanLoop(); });
  if (p->mb) p->modbus_thread = std::thread([p] { p->ModbusLoop(); });
  if (const int prio = config.simulation.realtime_priority; prio > 0) {
    // Best effort (needs CAP_SYS_NICE or an rtprio limit); the threads block in poll/recv, so
    // they never hold a core for longer than one frame's work.
    sched_param sp{};
    sp.sched_priority = prio;
    for (std::thread* t : {&p->can_thread, &p->modbus_thread}) {
      if (t->joinable()) pthread_setschedparam(t->native_handle(), SCHED_FIFO, &sp);
    }
    if (p->hub) p->hub->SetRealtimePriority(prio);  // the bus itself: every frame passes it
  }
  p->control_thread = std::thread([p] { p->ControlLoop(); });
  out->reset(new SimDrives(std::move(impl)));
  return Status::Ok();
}

}  // namespace armeye
