// binpick cell serve / cell describe: the simulated cell behind the cell protocol, and a look at
// any cell that speaks it (docs/robot-cell.md).
#include <atomic>
#include <chrono>
#include <csignal>
#include <ctime>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#include "app/cell_rpc/cell_server.h"
#include "app/cell_rpc/grpc_cell.h"
#include "app/cli/commands.h"
#include "app/workflows/picking_run.h"
#include "app/workflows/trial_runner.h"
#include "storage/store.h"

namespace binpick::app {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStop(int) { g_stop = true; }

struct ServeOptions {
  std::string listen = "127.0.0.1:50051";
  std::string part = "l_bracket";
  ArmLimits arm;
  std::string token_file;
  std::string tls_cert, tls_key;
  bool png_depth = false;
};

std::string ReadToken(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("--token-file " + path + ": cannot read it");
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.size() < 16)
    throw std::invalid_argument("--token-file " + path +
                                ": the token must be at least 16 characters");
  return token;
}

void RunServe(const ServeOptions& o) {
  Rig rig = MakeCellRig(o.part, o.arm);  // no pipeline: the client plans
  cell_rpc::ServerOptions options;
  options.listen = o.listen;
  if (!o.token_file.empty()) {
    options.token = ReadToken(o.token_file);
  } else if (const char* t = std::getenv("BINPICK_CELL_TOKEN")) {
    options.token = t;
  }
  options.tls_cert_file = o.tls_cert;
  options.tls_key_file = o.tls_key;
  options.png_depth = o.png_depth;
  options.log = [](const std::string& line) {
    const std::time_t now = std::time(nullptr);
    char stamp[32];
    std::strftime(stamp, sizeof stamp, "%H:%M:%S", std::localtime(&now));
    std::cout << stamp << " " << line << std::endl;
  };
  core::CellInfo info = rig.info;
  info.part_mesh_sha256 = storage::Sha256Hex(
      std::string_view(reinterpret_cast<const char*>(rig.mesh.data()), rig.mesh.size()));
  auto server = cell_rpc::CellServer::Start(*rig.cell, info, options);
  if (!server) throw std::invalid_argument(server.error());
  g_stop = false;
  auto previous_int = std::signal(SIGINT, OnStop);
  auto previous_term = std::signal(SIGTERM, OnStop);
  const std::string host = o.listen.substr(0, o.listen.rfind(':'));
  std::cout << "binpick cell: serving the " << info.name << " (" << info.part << ", "
            << info.num_parts << " parts a pile) on " << host << ":" << server.value()->port()
            << (options.token.empty() ? "" : ", token required")
            << (options.tls_cert_file.empty() ? "" : ", TLS") << "; Ctrl-C stops" << std::endl;
  std::thread waiter([&] { server.value()->Wait(); });
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  server.value()->Shutdown();
  waiter.join();
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  std::cout << "binpick cell: stopped" << std::endl;
}

void RunDescribe(const std::string& url) {
  auto endpoint = cell_rpc::ParseCellUrl(url);
  if (!endpoint) throw std::invalid_argument(endpoint.error());
  auto cell = cell_rpc::GrpcCell::Connect(endpoint.value());
  if (!cell) throw std::runtime_error(cell.error());
  const core::CellInfo info = cell.value()->Describe();
  auto health = cell.value()->Health();
  std::cout << url << ": " << info.name << (info.simulated ? " (simulated)" : " (real)") << "\n"
            << "  part " << info.part << ", " << info.num_parts << " parts a pile; mesh SHA-256 "
            << (info.part_mesh_sha256.empty() ? "not given" : info.part_mesh_sha256) << "\n"
            << "  bin inside " << info.bin.inner_x * 1e3 << " x " << info.bin.inner_y * 1e3
            << " mm, walls " << info.bin.wall_height * 1e3 << " mm high\n"
            << "  gripper " << info.gripper.name << ", preshape "
            << info.gripper.preshape_opening * 1e3 << " mm\n"
            << "  camera " << info.camera.width << " x " << info.camera.height << " px, fx "
            << info.camera.fx << ", at (" << info.X_WC.translation().transpose() << ") m\n"
            << "  digest " << (info.digest.empty() ? "not given" : info.digest) << "\n"
            << "  health: " << (health ? health.value() : health.error()) << "\n";
  if (!health) throw std::runtime_error(health.error());
}

}  // namespace

void RegisterCellCommands(CLI::App& app) {
  CLI::App* cell = app.add_subcommand(
      "cell", "The cell protocol (gRPC): serve the simulated cell, or look at a cell server");
  cell->require_subcommand(1);

  auto s = std::make_shared<ServeOptions>();
  CLI::App* serve = cell->add_subcommand(
      "serve",
      "Serve the simulated MuJoCo cell over the cell protocol, for collect, pick, experiment, "
      "demo and the GUI's Run panel with --cell grpc://HOST:PORT (docs/robot-cell.md)");
  serve
      ->add_option("--listen", s->listen,
                   "HOST:PORT to listen on (port 0: a free one, printed); an address other than "
                   "the loopback needs a token")
      ->capture_default_str();
  serve->add_option("--part-type", s->part, "Part of the piles (assets/parts)")
      ->capture_default_str();
  AddArmOptions(serve, s->arm);
  serve
      ->add_option("--token-file", s->token_file,
                   "A file whose first line is the token every call must carry (clients set "
                   "BINPICK_CELL_TOKEN); default: BINPICK_CELL_TOKEN, else none")
      ->check(CLI::ExistingFile);
  serve->add_option("--tls-cert", s->tls_cert, "PEM certificate chain: TLS (clients use grpcs://)")
      ->check(CLI::ExistingFile);
  serve->add_option("--tls-key", s->tls_key, "PEM private key of --tls-cert")
      ->check(CLI::ExistingFile);
  serve->add_flag("--png-depth", s->png_depth,
                  "Send depth frames as 16-bit PNG (smaller on a slow link)");
  serve->callback([s] { RunServe(*s); });

  auto url = std::make_shared<std::string>();
  CLI::App* describe = cell->add_subcommand(
      "describe", "Connect to a cell server and print its description and health");
  describe->add_option("url", *url, "grpc://HOST:PORT or grpcs://HOST:PORT")->required();
  describe->callback([url] { RunDescribe(*url); });
}

}  // namespace binpick::app
