#include "dds_codec.hpp"

#include <cmath>
#include <cstring>

#include <Eigen/Geometry>

namespace armeye::daemon::dds_codec {
namespace {

char* Dup(const std::string& s) {
  return dds_string_dup(s.c_str());
}

std::string Str(const char* s) {
  return s == nullptr ? std::string() : std::string(s);
}

template <typename Seq>
void AllocSeq(Seq* seq, std::size_t n) {
  using Elem = std::remove_pointer_t<decltype(seq->_buffer)>;
  seq->_length = seq->_maximum = static_cast<std::uint32_t>(n);
  seq->_release = true;
  if (n == 0) {
    seq->_buffer = nullptr;
    return;
  }
  seq->_buffer = static_cast<Elem*>(dds_alloc(n * sizeof(Elem)));
  std::memset(seq->_buffer, 0, n * sizeof(Elem));
}

void EncodeHeader(std::int64_t stamp_ns, const std::string& frame_id,
                  std_msgs_msg_dds__Header_* out) {
  out->stamp = EncodeTime(stamp_ns);
  out->frame_id = Dup(frame_id);
}

void EncodePose(const OrientedBox& box, geometry_msgs_msg_dds__Pose_* pose) {
  pose->position = {box.center_m.x(), box.center_m.y(), box.center_m.z()};
  // OrientedBox rows are the axes in the base frame: R_base_box has them as columns.
  Eigen::Quaterniond q(Eigen::Matrix3d(box.axes.transpose()));
  q.normalize();
  pose->orientation = {q.x(), q.y(), q.z(), q.w()};
}

OrientedBox DecodeBox(const vision_msgs_msg_dds__BoundingBox3D_& b) {
  OrientedBox box;
  box.center_m = {b.center.position.x, b.center.position.y, b.center.position.z};
  Eigen::Quaterniond q(b.center.orientation.w, b.center.orientation.x, b.center.orientation.y,
                       b.center.orientation.z);
  if (q.norm() < 1e-9) q = Eigen::Quaterniond::Identity();
  box.axes = q.normalized().toRotationMatrix().transpose();
  box.size_m = {b.size.x, b.size.y, b.size.z};
  return box;
}

std_msgs_msg_dds__ColorRGBA_ LabelColor(std::uint32_t label) {
  // Well-separated hues by the golden angle, full saturation.
  const double h = std::fmod(label * 0.618033988749895, 1.0) * 6.0;
  const double x = 1.0 - std::fabs(std::fmod(h, 2.0) - 1.0);
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0:
      r = 1, g = x;
      break;
    case 1:
      r = x, g = 1;
      break;
    case 2:
      g = 1, b = x;
      break;
    case 3:
      g = x, b = 1;
      break;
    case 4:
      r = x, b = 1;
      break;
    default:
      r = 1, b = x;
      break;
  }
  return {static_cast<float>(r), static_cast<float>(g), static_cast<float>(b), 0.6f};
}

}  // namespace

builtin_interfaces_msg_dds__Time_ EncodeTime(std::int64_t stamp_ns) {
  if (stamp_ns < 0) stamp_ns = 0;
  return {static_cast<std::int32_t>(stamp_ns / 1000000000),
          static_cast<std::uint32_t>(stamp_ns % 1000000000)};
}

std::int64_t DecodeTime(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<std::int64_t>(t.sec) * 1000000000 + t.nanosec;
}

void EncodeRequest(const ScanRequest& in, armeye_msgs_msg_dds__ScanRequest_* out) {
  EncodeHeader(in.stamp_ns, "", &out->header);
  out->request_id = Dup(in.request_id);
  out->mode = static_cast<std::uint8_t>(in.mode);
  out->seed_u = in.seed_u;
  out->seed_v = in.seed_v;
}

ScanRequest DecodeRequest(const armeye_msgs_msg_dds__ScanRequest_& in) {
  ScanRequest r;
  r.stamp_ns = DecodeTime(in.header.stamp);
  r.request_id = Str(in.request_id);
  r.mode = in.mode;
  r.seed_u = in.seed_u;
  r.seed_v = in.seed_v;
  return r;
}

void EncodeResult(const ScanResult& in, armeye_msgs_msg_dds__ScanResult_* out) {
  EncodeHeader(in.stamp_ns, "", &out->header);
  out->request_id = Dup(in.request_id);
  out->mode = static_cast<std::uint8_t>(in.mode);
  out->status = static_cast<std::uint8_t>(in.status);
  out->message = Dup(in.message);
  out->scan_path = Dup(in.scan_path);
  out->handles = in.handles;
  out->objects = in.objects;
  out->queued_s = in.timings.queued_s;
  out->acquisition_s = in.timings.acquisition_s;
  out->reconstruction_s = in.timings.reconstruction_s;
  out->processing_s = in.timings.processing_s;
  out->publication_s = in.timings.publication_s;
  out->total_s = in.timings.total_s;
}

ScanResult DecodeResult(const armeye_msgs_msg_dds__ScanResult_& in) {
  ScanResult r;
  r.stamp_ns = DecodeTime(in.header.stamp);
  r.request_id = Str(in.request_id);
  r.mode = in.mode;
  r.status = static_cast<ResultStatus>(in.status);
  r.message = Str(in.message);
  r.scan_path = Str(in.scan_path);
  r.handles = in.handles;
  r.objects = in.objects;
  r.timings = {in.queued_s,     in.acquisition_s, in.reconstruction_s,
               in.processing_s, in.publication_s, in.total_s};
  return r;
}

void EncodeStatus(const StatusReport& in, armeye_msgs_msg_dds__Status_* out) {
  EncodeHeader(in.stamp_ns, "", &out->header);
  out->state = static_cast<std::uint8_t>(in.state);
  out->state_label = Dup(StateName(in.state));
  out->fault = Dup(in.fault);
  out->busy = in.busy;
  out->current_request_id = Dup(in.current_request_id);
  out->queue_length = in.queue_length;
  out->requests_received = in.requests_received;
  out->requests_succeeded = in.requests_succeeded;
  out->requests_failed = in.requests_failed;
  out->requests_rejected = in.requests_rejected;
  out->scans_saved = in.scans_saved;
  out->scans_pruned = in.scans_pruned;
  out->faults = in.faults;
  out->last_acquisition_s = in.last.acquisition_s;
  out->last_reconstruction_s = in.last.reconstruction_s;
  out->last_processing_s = in.last.processing_s;
  out->last_total_s = in.last.total_s;
  out->control_period_max_s = in.control_period_max_s;
  out->uptime_s = in.uptime_s;
}

StatusReport DecodeStatus(const armeye_msgs_msg_dds__Status_& in) {
  StatusReport s;
  s.stamp_ns = DecodeTime(in.header.stamp);
  s.state = in.state <= static_cast<int>(LifecycleState::kFinalized)
                ? static_cast<LifecycleState>(in.state)
                : LifecycleState::kError;
  s.fault = Str(in.fault);
  s.busy = in.busy;
  s.current_request_id = Str(in.current_request_id);
  s.queue_length = in.queue_length;
  s.requests_received = in.requests_received;
  s.requests_succeeded = in.requests_succeeded;
  s.requests_failed = in.requests_failed;
  s.requests_rejected = in.requests_rejected;
  s.scans_saved = in.scans_saved;
  s.scans_pruned = in.scans_pruned;
  s.faults = in.faults;
  s.last.acquisition_s = in.last_acquisition_s;
  s.last.reconstruction_s = in.last_reconstruction_s;
  s.last.processing_s = in.last_processing_s;
  s.last.total_s = in.last_total_s;
  s.control_period_max_s = in.control_period_max_s;
  s.uptime_s = in.uptime_s;
  return s;
}

void EncodeJointStates(const JointStates& in, sensor_msgs_msg_dds__JointState_* out) {
  EncodeHeader(in.stamp_ns, "", &out->header);
  AllocSeq(&out->name, in.names.size());
  for (std::size_t i = 0; i < in.names.size(); ++i) out->name._buffer[i] = Dup(in.names[i]);
  AllocSeq(&out->position, in.position_rad.size());
  for (std::size_t i = 0; i < in.position_rad.size(); ++i) {
    out->position._buffer[i] = in.position_rad[i];
  }
  AllocSeq(&out->velocity, in.velocity_rad_s.size());
  for (std::size_t i = 0; i < in.velocity_rad_s.size(); ++i) {
    out->velocity._buffer[i] = in.velocity_rad_s[i];
  }
  AllocSeq(&out->effort, 0);
}

JointStates DecodeJointStates(const sensor_msgs_msg_dds__JointState_& in) {
  JointStates j;
  j.stamp_ns = DecodeTime(in.header.stamp);
  for (std::uint32_t i = 0; i < in.name._length; ++i) j.names.push_back(Str(in.name._buffer[i]));
  j.position_rad.assign(in.position._buffer, in.position._buffer + in.position._length);
  j.velocity_rad_s.assign(in.velocity._buffer, in.velocity._buffer + in.velocity._length);
  return j;
}

void EncodeDetections(const DetectionSet& in, vision_msgs_msg_dds__Detection3DArray_* out) {
  EncodeHeader(in.stamp_ns, in.frame_id, &out->header);
  AllocSeq(&out->detections, in.detections.size());
  for (std::size_t i = 0; i < in.detections.size(); ++i) {
    const Detection& d = in.detections[i];
    vision_msgs_msg_dds__Detection3D_& o = out->detections._buffer[i];
    EncodeHeader(in.stamp_ns, in.frame_id, &o.header);
    AllocSeq(&o.results, 1);
    vision_msgs_msg_dds__ObjectHypothesisWithPose_& h = o.results._buffer[0];
    h.hypothesis.class_id = Dup(d.class_id);
    h.hypothesis.score = d.score;
    EncodePose(d.box, &h.pose.pose);
    EncodePose(d.box, &o.bbox.center);
    o.bbox.size = {d.box.size_m.x(), d.box.size_m.y(), d.box.size_m.z()};
    o.id = Dup(d.id);
  }
}

DetectionSet DecodeDetections(const vision_msgs_msg_dds__Detection3DArray_& in) {
  DetectionSet set;
  set.frame_id = Str(in.header.frame_id);
  set.stamp_ns = DecodeTime(in.header.stamp);
  for (std::uint32_t i = 0; i < in.detections._length; ++i) {
    const vision_msgs_msg_dds__Detection3D_& o = in.detections._buffer[i];
    Detection d;
    d.id = Str(o.id);
    if (o.results._length > 0) {
      d.class_id = Str(o.results._buffer[0].hypothesis.class_id);
      d.score = o.results._buffer[0].hypothesis.score;
    }
    d.box = DecodeBox(o.bbox);
    // Object ids are "<request>/<label>".
    if (const auto slash = d.id.rfind('/'); slash != std::string::npos) {
      try {
        d.label = static_cast<std::uint32_t>(std::stoul(d.id.substr(slash + 1)));
      } catch (const std::exception&) {
        d.label = 0;
      }
    }
    set.detections.push_back(d);
  }
  return set;
}

void EncodeCloud(const LabelledCloud& in, sensor_msgs_msg_dds__PointCloud2_* out) {
  const PointCloud& c = in.cloud;
  const bool has_rgb = !c.rgb.empty() && c.rgb.size() == c.size();
  const bool has_label = !c.label.empty() && c.label.size() == c.size();
  EncodeHeader(in.stamp_ns, in.frame_id, &out->header);
  std::size_t nf = 3 + (has_rgb ? 1 : 0) + (has_label ? 1 : 0);
  AllocSeq(&out->fields, nf);
  std::uint32_t offset = 0;
  std::size_t f = 0;
  auto field = [&](const char* name, std::uint8_t type, std::uint32_t bytes) {
    out->fields._buffer[f++] = {Dup(name), offset, type, 1};
    offset += bytes;
  };
  field("x", sensor_msgs_msg_dds__PointField_Constants_FLOAT32_, 4);
  field("y", sensor_msgs_msg_dds__PointField_Constants_FLOAT32_, 4);
  field("z", sensor_msgs_msg_dds__PointField_Constants_FLOAT32_, 4);
  if (has_rgb) field("rgb", sensor_msgs_msg_dds__PointField_Constants_FLOAT32_, 4);
  if (has_label) field("label", sensor_msgs_msg_dds__PointField_Constants_UINT32_, 4);
  const std::uint32_t step = offset;
  out->height = 1;
  out->width = static_cast<std::uint32_t>(c.size());
  out->is_bigendian = false;
  out->point_step = step;
  out->row_step = step * out->width;
  AllocSeq(&out->data, static_cast<std::size_t>(step) * c.size());
  bool dense = true;
  for (std::size_t i = 0; i < c.size(); ++i) {
    std::uint8_t* p = out->data._buffer + i * step;
    const Eigen::Vector3f& q = c.xyz_m[i];
    dense = dense && q.allFinite();
    std::memcpy(p, q.data(), 12);  // x, y, z little endian (the host, x86/ARM LE)
    std::uint32_t off = 12;
    if (has_rgb) {
      const std::uint32_t packed = (static_cast<std::uint32_t>(c.rgb[i][0]) << 16) |
                                   (static_cast<std::uint32_t>(c.rgb[i][1]) << 8) | c.rgb[i][2];
      std::memcpy(p + off, &packed, 4);
      off += 4;
    }
    if (has_label) std::memcpy(p + off, &c.label[i], 4);
  }
  out->is_dense = dense;
}

bool DecodeCloud(const sensor_msgs_msg_dds__PointCloud2_& in, LabelledCloud* out,
                 std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = "PointCloud2: " + why;
    return false;
  };
  if (in.is_bigendian) return fail("big-endian clouds are not supported");
  struct Field {
    int offset = -1;
    int type = 0;
  };
  Field x, y, z, rgb, label;
  for (std::uint32_t i = 0; i < in.fields._length; ++i) {
    const auto& f = in.fields._buffer[i];
    const std::string name = Str(f.name);
    Field v{static_cast<int>(f.offset), f.datatype};
    if (name == "x") x = v;
    if (name == "y") y = v;
    if (name == "z") z = v;
    if (name == "rgb" || name == "rgba") rgb = v;
    if (name == "label") label = v;
  }
  for (const Field* f : {&x, &y, &z}) {
    if (f->offset < 0 || f->type != sensor_msgs_msg_dds__PointField_Constants_FLOAT32_) {
      return fail("needs float32 fields x, y and z");
    }
  }
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  const std::size_t step = in.point_step;
  if (n > 0 && (step < 12 || in.data._length < (n - 1) * step + step)) {
    return fail("data holds " + std::to_string(in.data._length) + " bytes, " + std::to_string(n) +
                " points of " + std::to_string(step) + " need more");
  }
  for (const Field* f : {&x, &y, &z, &rgb, &label}) {
    if (f->offset >= 0 && static_cast<std::size_t>(f->offset) + 4 > step) {
      return fail("a field lies outside point_step " + std::to_string(step));
    }
  }
  const bool has_rgb =
      rgb.offset >= 0 && (rgb.type == sensor_msgs_msg_dds__PointField_Constants_FLOAT32_ ||
                          rgb.type == sensor_msgs_msg_dds__PointField_Constants_UINT32_);
  const bool has_label =
      label.offset >= 0 && (label.type == sensor_msgs_msg_dds__PointField_Constants_UINT32_ ||
                            label.type == sensor_msgs_msg_dds__PointField_Constants_UINT16_);
  out->frame_id = Str(in.header.frame_id);
  out->stamp_ns = DecodeTime(in.header.stamp);
  PointCloud& c = out->cloud;
  c = PointCloud();
  c.xyz_m.resize(n);
  if (has_rgb) c.rgb.resize(n);
  if (has_label) c.label.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = in.data._buffer + i * step;
    std::memcpy(&c.xyz_m[i].x(), p + x.offset, 4);
    std::memcpy(&c.xyz_m[i].y(), p + y.offset, 4);
    std::memcpy(&c.xyz_m[i].z(), p + z.offset, 4);
    if (has_rgb) {
      std::uint32_t packed;
      std::memcpy(&packed, p + rgb.offset, 4);
      c.rgb[i] = {static_cast<std::uint8_t>(packed >> 16), static_cast<std::uint8_t>(packed >> 8),
                  static_cast<std::uint8_t>(packed)};
    }
    if (has_label) {
      if (label.type == sensor_msgs_msg_dds__PointField_Constants_UINT32_) {
        std::memcpy(&c.label[i], p + label.offset, 4);
      } else {
        std::uint16_t l16;
        std::memcpy(&l16, p + label.offset, 2);
        c.label[i] = l16;
      }
    }
  }
  return true;
}

void EncodeMarkers(const DetectionSet& handles, const DetectionSet& objects,
                   visualization_msgs_msg_dds__MarkerArray_* out) {
  const std::size_t n = 1 + 2 * (handles.detections.size() + objects.detections.size());
  AllocSeq(&out->markers, n);
  std::size_t k = 0;
  const std::int64_t stamp = std::max(handles.stamp_ns, objects.stamp_ns);
  const std::string frame = handles.detections.empty() ? objects.frame_id : handles.frame_id;
  auto base = [&](visualization_msgs_msg_dds__Marker_& m, const char* ns, int id, int type) {
    EncodeHeader(stamp, frame, &m.header);
    m.ns = Dup(ns);
    m.id = id;
    m.type = type;
    m.action = visualization_msgs_msg_dds__Marker_Constants_ADD_;
    m.pose.orientation.w = 1.0;
    m.texture_resource = Dup("");
    m.texture.header.frame_id = Dup("");
    m.texture.format = Dup("");
    m.text = Dup("");
    m.mesh_resource = Dup("");
    m.mesh_file.filename = Dup("");
  };
  {
    visualization_msgs_msg_dds__Marker_& clear = out->markers._buffer[k++];
    base(clear, "armeye", 0, visualization_msgs_msg_dds__Marker_Constants_CUBE_);
    clear.action = visualization_msgs_msg_dds__Marker_Constants_DELETEALL_;
  }
  auto add = [&](const DetectionSet& set, const char* ns, bool handle) {
    int id = 0;
    for (const Detection& d : set.detections) {
      visualization_msgs_msg_dds__Marker_& cube = out->markers._buffer[k++];
      base(cube, ns, id, visualization_msgs_msg_dds__Marker_Constants_CUBE_);
      EncodePose(d.box, &cube.pose);
      cube.scale = {std::max(d.box.size_m.x(), 1e-3), std::max(d.box.size_m.y(), 1e-3),
                    std::max(d.box.size_m.z(), 1e-3)};
      cube.color =
          handle ? std_msgs_msg_dds__ColorRGBA_{1.0f, 0.55f, 0.0f, 0.7f} : LabelColor(d.label);
      visualization_msgs_msg_dds__Marker_& text = out->markers._buffer[k++];
      base(text, ns, id + 100000, visualization_msgs_msg_dds__Marker_Constants_TEXT_VIEW_FACING_);
      dds_free(text.text);
      text.text = Dup(handle ? "handle" : "object " + std::to_string(d.label));
      text.pose.position = {d.box.center_m.x(), d.box.center_m.y(),
                            d.box.center_m.z() + 0.5 * d.box.size_m.maxCoeff() + 0.02};
      text.scale = {0.0, 0.0, 0.03};
      text.color = {1.0f, 1.0f, 1.0f, 1.0f};
      ++id;
    }
  };
  add(handles, "armeye/handles", true);
  add(objects, "armeye/objects", false);
}

nlohmann::json MarkersToJson(const visualization_msgs_msg_dds__MarkerArray_& in) {
  nlohmann::json markers = nlohmann::json::array();
  for (std::uint32_t i = 0; i < in.markers._length; ++i) {
    const auto& m = in.markers._buffer[i];
    nlohmann::json j = {{"ns", Str(m.ns)},
                        {"id", m.id},
                        {"type", m.type},
                        {"action", m.action},
                        {"position_m", {m.pose.position.x, m.pose.position.y, m.pose.position.z}},
                        {"scale", {m.scale.x, m.scale.y, m.scale.z}}};
    if (m.text != nullptr && m.text[0] != '\0') j["text"] = Str(m.text);
    markers.push_back(j);
  }
  return {{"markers", markers}};
}

}  // namespace armeye::daemon::dds_codec
