#include "storage/mcap_frames.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

namespace binpick::storage {
namespace {

struct Bad : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// XCDR1 as ROS 2 writes it: a 4-byte encapsulation header (0x00 0x01: little-endian CDR), then
// each primitive aligned to its size from the end of that header.
class Cdr {
 public:
  explicit Cdr(std::string_view data) : d_(data) {
    if (d_.size() < 4) throw Bad("shorter than its CDR header");
    if (d_[0] != 0 || (d_[1] != 1 && d_[1] != 0))
      throw Bad("not CDR (encapsulation " + std::to_string(int(d_[1])) + ")");
    little_ = d_[1] == 1;
    at_ = 4;
  }
  template <typename T>
  T Get() {
    Align(sizeof(T));
    if (d_.size() - at_ < sizeof(T)) throw Bad("truncated");
    unsigned char b[sizeof(T)];
    std::memcpy(b, d_.data() + at_, sizeof(T));
    if (!little_) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string String() {
    const auto n = Get<uint32_t>();
    if (n == 0 || d_.size() - at_ < n) throw Bad("truncated string");
    std::string s(d_.substr(at_, n - 1));  // without its terminating NUL
    at_ += n;
    return s;
  }
  std::string_view Bytes() {
    const auto n = Get<uint32_t>();
    if (d_.size() - at_ < n) throw Bad("truncated byte sequence");
    const auto s = d_.substr(at_, n);
    at_ += n;
    return s;
  }
  void Header(std::string& frame_id) {
    Get<int32_t>();   // stamp.sec
    Get<uint32_t>();  // stamp.nanosec
    frame_id = String();
  }

 private:
  void Align(size_t n) {
    const size_t rel = at_ - 4;
    at_ += (n - rel % n) % n;
    if (at_ > d_.size()) throw Bad("truncated");
  }
  std::string_view d_;
  size_t at_ = 0;
  bool little_ = true;
};

std::string DecodeBase64(const std::string& s) {
  static const std::string kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    if (c == '=') break;
    const auto v = kAlphabet.find(c);
    if (v == std::string::npos) throw Bad("data is not base64");
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

// An image as it came: its size, encoding, row step and bytes.
struct RawImage {
  std::string frame;
  uint32_t width = 0, height = 0, step = 0;
  std::string encoding;
  bool big_endian = false;
  std::string data;
};

RawImage ImageOf(const McapMessage& m, bool json) {
  RawImage r;
  if (json) {
    const auto j = nlohmann::json::parse(m.data);
    r.frame = j.at("frame_id").get<std::string>();
    r.width = j.at("width").get<uint32_t>();
    r.height = j.at("height").get<uint32_t>();
    r.encoding = j.at("encoding").get<std::string>();
    r.step = j.at("step").get<uint32_t>();
    r.data = DecodeBase64(j.at("data").get<std::string>());
    return r;
  }
  Cdr c(m.data);
  c.Header(r.frame);
  r.height = c.Get<uint32_t>();
  r.width = c.Get<uint32_t>();
  r.encoding = c.String();
  r.big_endian = c.Get<uint8_t>() != 0;
  r.step = c.Get<uint32_t>();
  r.data = std::string(c.Bytes());
  return r;
}

core::PinholeCamera CameraOf(const McapMessage& m, bool json) {
  core::PinholeCamera cam;
  double k[9];
  if (json) {
    const auto j = nlohmann::json::parse(m.data);
    cam.width = j.at("width").get<int>();
    cam.height = j.at("height").get<int>();
    for (int i = 0; i < 9; ++i) k[i] = j.at("K").at(static_cast<size_t>(i)).get<double>();
  } else {
    Cdr c(m.data);
    std::string frame;
    c.Header(frame);
    cam.height = static_cast<int>(c.Get<uint32_t>());
    cam.width = static_cast<int>(c.Get<uint32_t>());
    c.String();  // distortion model
    const auto n = c.Get<uint32_t>();
    for (uint32_t i = 0; i < n; ++i) c.Get<double>();  // D: the frames are taken as rectified
    for (double& v : k) v = c.Get<double>();
  }
  cam.fx = k[0];
  cam.cx = k[2];
  cam.fy = k[4];
  cam.cy = k[5];
  return cam;
}

struct Edge {
  std::string parent;
  core::Pose X_PC;
};

void AddTransforms(const McapMessage& m, bool json, std::map<std::string, Edge>& tree) {
  auto pose = [](double tx, double ty, double tz, double qx, double qy, double qz, double qw) {
    core::Pose X = core::Pose::Identity();
    X.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    X.translation() = Eigen::Vector3d(tx, ty, tz);
    return X;
  };
  if (json) {
    const auto j = nlohmann::json::parse(m.data);
    for (const auto& t : j.at("transforms")) {
      const auto& p = t.at("translation");
      const auto& q = t.at("rotation");
      tree[t.at("child_frame_id").get<std::string>()] = {
          t.at("parent_frame_id").get<std::string>(),
          pose(p.at("x"), p.at("y"), p.at("z"), q.at("x"), q.at("y"), q.at("z"), q.at("w"))};
    }
    return;
  }
  Cdr c(m.data);
  const auto n = c.Get<uint32_t>();
  for (uint32_t i = 0; i < n; ++i) {
    Edge e;
    c.Header(e.parent);
    const std::string child = c.String();
    double v[7];
    for (double& x : v) x = c.Get<double>();
    e.X_PC = pose(v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
    tree[child] = std::move(e);
  }
}

std::vector<uint16_t> DepthCounts(const RawImage& r, double unit) {
  const bool f32 = r.encoding == "32FC1";
  if (!f32 && r.encoding != "16UC1" && r.encoding != "mono16")
    throw Bad("encoding " + r.encoding + " is not a depth image's (16UC1, mono16 or 32FC1)");
  const uint32_t px = f32 ? 4 : 2;
  if (r.width == 0 || r.height == 0 || r.step < r.width * px ||
      r.data.size() < static_cast<size_t>(r.step) * r.height) {
    throw Bad(std::to_string(r.width) + "x" + std::to_string(r.height) + " " + r.encoding +
              " image of step " + std::to_string(r.step) + " has " + std::to_string(r.data.size()) +
              " bytes");
  }
  std::vector<uint16_t> out(static_cast<size_t>(r.width) * r.height);
  const bool swap = r.big_endian;
  for (uint32_t y = 0; y < r.height; ++y) {
    for (uint32_t x = 0; x < r.width; ++x) {
      unsigned char b[4];
      std::memcpy(b, r.data.data() + static_cast<size_t>(y) * r.step + x * px, px);
      if (swap) std::reverse(b, b + px);
      uint16_t& d = out[static_cast<size_t>(y) * r.width + x];
      if (f32) {
        float m;
        std::memcpy(&m, b, 4);
        const double counts = std::isfinite(m) && m > 0 ? std::round(m / unit) : 0;
        d = counts > 65535 ? 0 : static_cast<uint16_t>(counts);  // out of range: no return
      } else {
        uint16_t v;
        std::memcpy(&v, b, 2);
        d = static_cast<uint16_t>(std::lround(v * 0.001 / unit));  // 16UC1: millimetres
      }
    }
  }
  return out;
}

std::string FindTopic(const McapFile& f, const std::string& asked, const char* what,
                      std::initializer_list<const char*> schemas) {
  std::vector<std::string> found;
  for (const auto& ch : f.channels) {
    const auto* s = f.Schema(ch.schema_id);
    for (const char* name : schemas) {
      if (s && s->name == name) found.push_back(ch.topic);
    }
  }
  if (!asked.empty()) {
    for (const auto& t : found) {
      if (t == asked) return t;
    }
    throw Bad("no " + std::string(what) + " topic " + asked +
              (found.empty() ? " (the file has none)" : ""));
  }
  if (found.empty()) return "";
  if (found.size() > 1) {
    std::string list;
    for (const auto& t : found) list += (list.empty() ? "" : ", ") + t;
    throw Bad("several " + std::string(what) + " topics (" + list + "): choose one");
  }
  return found.front();
}

bool IsJson(const McapFile& f, const std::string& topic) {
  const auto* ch = f.Channel(topic);
  return ch && ch->message_encoding == "json";
}

// The pose of `camera_frame` in `world` (empty: the root of its tree) by the transforms so
// far, with the frame it is in; nullopt when the tree has no chain there.
std::optional<std::pair<core::Pose, std::string>> PoseIn(const std::map<std::string, Edge>& tree,
                                                         const std::string& camera_frame,
                                                         const std::string& world) {
  core::Pose X = core::Pose::Identity();
  std::string frame = camera_frame;
  int hops = 0;
  while (frame != world && tree.count(frame) && hops++ < 64) {
    X = tree.at(frame).X_PC * X;
    frame = tree.at(frame).parent;
  }
  if (hops == 0 || (!world.empty() && frame != world)) return std::nullopt;
  return std::pair{X, frame};
}

}  // namespace

core::Result<std::vector<McapDepthFrame>> DepthFramesOf(const McapFile& f,
                                                        const McapFrameOptions& o) {
  using R = core::Result<std::vector<McapDepthFrame>>;
  std::string where;
  try {
    const std::string image_topic =
        FindTopic(f, o.depth_topic, "image", {"sensor_msgs/msg/Image", "foxglove.RawImage"});
    if (image_topic.empty())
      return R::Error("no depth image topic (sensor_msgs/msg/Image or foxglove.RawImage)");
    const std::string info_topic =
        FindTopic(f, o.info_topic, "camera info",
                  {"sensor_msgs/msg/CameraInfo", "foxglove.CameraCalibration"});
    if (info_topic.empty()) return R::Error("no camera info topic for " + image_topic);
    std::vector<std::string> tf_topics;
    for (const auto& ch : f.channels) {
      const auto* s = f.Schema(ch.schema_id);
      if (s && (s->name == "tf2_msgs/msg/TFMessage" || s->name == "foxglove.FrameTransforms"))
        tf_topics.push_back(ch.topic);
    }
    const McapChannel* image_ch = f.Channel(image_topic);
    const McapChannel* info_ch = f.Channel(info_topic);
    std::optional<core::PinholeCamera> camera;
    std::map<std::string, Edge> tree;
    std::vector<McapDepthFrame> frames;
    // per image: whether a camera info came before it, and its pose by the transforms so far
    // (a camera on an arm moves: each image takes the tree at its moment)
    std::vector<std::pair<bool, std::optional<std::pair<core::Pose, std::string>>>> state;
    int index = 0;
    for (const auto& m : f.messages) {
      const auto* ch = &f.channels[0];
      for (const auto& c : f.channels) {
        if (c.id == m.channel_id) ch = &c;
      }
      where = ch->topic + " message " + std::to_string(index++);
      if (ch == info_ch) {
        camera = CameraOf(m, IsJson(f, info_topic));
      } else if (std::find(tf_topics.begin(), tf_topics.end(), ch->topic) != tf_topics.end()) {
        AddTransforms(m, ch->message_encoding == "json", tree);
      } else if (ch == image_ch) {
        const RawImage raw = ImageOf(m, IsJson(f, image_topic));
        McapDepthFrame d;
        d.log_time = m.log_time;
        d.topic = image_topic;
        d.camera_frame = raw.frame;
        d.image.depth_unit = o.depth_unit;
        d.image.depth = DepthCounts(raw, o.depth_unit);
        d.image.camera.width = static_cast<int>(raw.width);
        d.image.camera.height = static_cast<int>(raw.height);
        if (camera) d.image.camera = *camera;
        state.emplace_back(camera.has_value(), PoseIn(tree, raw.frame, o.world_frame));
        frames.push_back(std::move(d));
      }
    }
    where.clear();
    if (frames.empty()) return R::Error("no messages on " + image_topic);
    if (!camera) return R::Error("no camera info on " + info_topic);
    for (size_t k = 0; k < frames.size(); ++k) {
      McapDepthFrame& d = frames[k];
      if (!state[k].first) d.image.camera = *camera;  // the first camera info, for images before it
      if (d.image.camera.width * d.image.camera.height != static_cast<int>(d.image.depth.size())) {
        return R::Error(image_topic + ": a " + std::to_string(d.image.depth.size()) +
                        "-pixel image for a " + std::to_string(d.image.camera.width) + "x" +
                        std::to_string(d.image.camera.height) + " camera info");
      }
      // the camera's pose: up the transform tree to the world frame (or the tree's root), as it
      // stood at the image, else as it stands at the end (transforms published after it)
      auto pose = state[k].second;
      if (!pose) pose = PoseIn(tree, d.camera_frame, o.world_frame);
      if (pose) {
        d.image.X_WC = pose->first;
        d.world_frame = pose->second;
      } else if (o.X_WC) {
        d.image.X_WC = *o.X_WC;
        d.world_frame = o.world_frame.empty() ? "world" : o.world_frame;
      } else {
        return R::Error("no transform of camera frame '" + d.camera_frame + "' to " +
                        (o.world_frame.empty() ? "a world frame" : "'" + o.world_frame + "'") +
                        " in the file: give --camera-pose");
      }
      d.image.Validate();
    }
    return R::Ok(std::move(frames));
  } catch (const Bad& e) {
    return R::Error(where.empty() ? e.what() : where + ": " + e.what());
  } catch (const nlohmann::json::exception& e) {
    return R::Error(where + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    return R::Error(e.what());
  }
}

}  // namespace binpick::storage
