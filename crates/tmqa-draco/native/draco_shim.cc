// A C interface to Google's Draco (Debian's libdraco-dev, 1.5.5) for tmqa: encode a
// corner-indexed triangle mesh (positions, texture coordinates, vertex colours) and decode a
// bitstream.
//
// The mesh is handed to Draco the way draco_encoder's OBJ reader (io/obj_decoder.cc) hands
// it over: one point per face corner, attribute values mapped explicitly, then values and
// point ids deduplicated. That makes our bitstream the one `draco_encoder` writes for the
// same OBJ, so the sizes agree.
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/mesh/mesh.h"

namespace {

void set_message(char *message, size_t message_len, const std::string &text) {
  if (message_len == 0) return;
  std::strncpy(message, text.c_str(), message_len - 1);
  message[message_len - 1] = '\0';
}

// Adds a float attribute with |num_values| values of |components| floats and maps corner c
// (= point c) to value |corner_values[c]|.
void add_corner_attribute(draco::Mesh *mesh, draco::GeometryAttribute::Type type,
                          int components, const float *values, uint32_t num_values,
                          const uint32_t *corner_values, uint32_t num_corners) {
  draco::GeometryAttribute attribute;
  attribute.Init(type, nullptr, components, draco::DT_FLOAT32, false,
                 sizeof(float) * components, 0);
  const int id = mesh->AddAttribute(attribute, false, num_values);
  draco::PointAttribute *added = mesh->attribute(id);
  for (uint32_t i = 0; i < num_values; ++i) {
    added->SetAttributeValue(draco::AttributeValueIndex(i), values + size_t(i) * components);
  }
  for (uint32_t c = 0; c < num_corners; ++c) {
    added->SetPointMapEntry(draco::PointIndex(c), draco::AttributeValueIndex(corner_values[c]));
  }
}

}  // namespace

extern "C" {

// Encodes the mesh; quantization bits of 0 leave that attribute unquantized; |speed| is
// Draco's encoding/decoding speed (draco_encoder's -cl N means speed 10 - N). On success
// returns 0 and a malloc'd buffer in |out| (free with tmqa_draco_free).
// |colours| (RGB, one per position, indexed by |position_corners|) may be null; |qc| is
// their quantization bits, 0 for none.
int tmqa_draco_encode(const float *positions, uint32_t num_positions, const float *uvs,
                      uint32_t num_uvs, const uint32_t *position_corners,
                      const uint32_t *uv_corners, uint32_t num_faces, const float *colours,
                      int qp, int qt, int qc, int speed, unsigned char **out,
                      size_t *out_len, char *message, size_t message_len) {
  try {
    const uint32_t num_corners = 3 * num_faces;
    draco::Mesh mesh;
    mesh.set_num_points(num_corners);
    for (uint32_t f = 0; f < num_faces; ++f) {
      mesh.AddFace({draco::PointIndex(3 * f), draco::PointIndex(3 * f + 1),
                    draco::PointIndex(3 * f + 2)});
    }
    add_corner_attribute(&mesh, draco::GeometryAttribute::POSITION, 3, positions,
                         num_positions, position_corners, num_corners);
    if (uvs != nullptr) {
      add_corner_attribute(&mesh, draco::GeometryAttribute::TEX_COORD, 2, uvs, num_uvs,
                           uv_corners, num_corners);
    }
    if (colours != nullptr) {
      add_corner_attribute(&mesh, draco::GeometryAttribute::COLOR, 3, colours, num_positions,
                           position_corners, num_corners);
    }
    if (!mesh.DeduplicateAttributeValues()) {
      set_message(message, message_len, "attribute deduplication failed");
      return 1;
    }
    mesh.DeduplicatePointIds();
    draco::Encoder encoder;
    encoder.SetSpeedOptions(speed, speed);
    if (qp > 0) encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, qp);
    if (qt > 0) encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, qt);
    if (qc > 0) encoder.SetAttributeQuantization(draco::GeometryAttribute::COLOR, qc);
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
    if (!status.ok()) {
      set_message(message, message_len, status.error_msg_string());
      return 1;
    }
    *out_len = buffer.size();
    *out = static_cast<unsigned char *>(std::malloc(buffer.size() ? buffer.size() : 1));
    std::memcpy(*out, buffer.data(), buffer.size());
    return 0;
  } catch (const std::exception &e) {
    set_message(message, message_len, e.what());
    return 1;
  }
}

// A decoded mesh, point-indexed as Draco keeps it: every point has one value of each
// attribute; |uvs| is null when the requested attribute is absent.
struct TmqaDracoMesh {
  uint32_t num_points;
  uint32_t num_faces;
  float *positions;  // 3 * num_points
  float *uvs;        // 2 * num_points, or null
  float *colours;    // 3 * num_points (RGB; an alpha component is dropped), or null
  uint32_t *faces;   // 3 * num_faces point indices
};

// Decodes a Draco mesh. |position_id|, |uv_id| and |colour_id| are attribute unique ids (as
// glTF's KHR_draco_mesh_compression names them), or -1 for the first attribute of that type.
int tmqa_draco_decode(const unsigned char *data, size_t len, int position_id, int uv_id,
                      int colour_id, TmqaDracoMesh **out, char *message,
                      size_t message_len) {
  try {
    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char *>(data), len);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) {
      set_message(message, message_len, decoded.status().error_msg_string());
      return 1;
    }
    const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
    auto find = [&](int id, draco::GeometryAttribute::Type type) {
      return id >= 0 ? mesh->GetAttributeByUniqueId(id) : mesh->GetNamedAttribute(type);
    };
    const draco::PointAttribute *position = find(position_id, draco::GeometryAttribute::POSITION);
    const draco::PointAttribute *uv = find(uv_id, draco::GeometryAttribute::TEX_COORD);
    if (position == nullptr || position->num_components() != 3) {
      set_message(message, message_len, "the Draco mesh has no 3-component position attribute");
      return 1;
    }
    if (uv != nullptr && uv->num_components() != 2) {
      set_message(message, message_len, "the Draco texture coordinates do not have 2 components");
      return 1;
    }
    const draco::PointAttribute *colour = find(colour_id, draco::GeometryAttribute::COLOR);
    if (colour != nullptr && colour->num_components() != 3 && colour->num_components() != 4) {
      set_message(message, message_len, "the Draco colours do not have 3 or 4 components");
      return 1;
    }
    auto *result = static_cast<TmqaDracoMesh *>(std::calloc(1, sizeof(TmqaDracoMesh)));
    result->num_points = mesh->num_points();
    result->num_faces = mesh->num_faces();
    result->positions = static_cast<float *>(std::malloc(sizeof(float) * 3 * (result->num_points + 1)));
    result->faces = static_cast<uint32_t *>(std::malloc(sizeof(uint32_t) * 3 * (result->num_faces + 1)));
    if (uv != nullptr) {
      result->uvs = static_cast<float *>(std::malloc(sizeof(float) * 2 * (result->num_points + 1)));
    }
    if (colour != nullptr) {
      result->colours = static_cast<float *>(std::malloc(sizeof(float) * 3 * (result->num_points + 1)));
    }
    for (draco::PointIndex p(0); p < mesh->num_points(); ++p) {
      if (colour != nullptr) {
        // ConvertValue maps normalized integers to [0, 1]; the first 3 components are RGB.
        colour->ConvertValue<float>(colour->mapped_index(p), 3, result->colours + 3 * size_t(p.value()));
      }
      position->ConvertValue<float>(position->mapped_index(p), 3, result->positions + 3 * size_t(p.value()));
      if (uv != nullptr) {
        uv->ConvertValue<float>(uv->mapped_index(p), 2, result->uvs + 2 * size_t(p.value()));
      }
    }
    for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f) {
      for (int c = 0; c < 3; ++c) {
        result->faces[3 * size_t(f.value()) + c] = mesh->face(f)[c].value();
      }
    }
    *out = result;
    return 0;
  } catch (const std::exception &e) {
    set_message(message, message_len, e.what());
    return 1;
  }
}

void tmqa_draco_free(unsigned char *buffer) { std::free(buffer); }

void tmqa_draco_free_mesh(TmqaDracoMesh *mesh) {
  if (mesh == nullptr) return;
  std::free(mesh->positions);
  std::free(mesh->uvs);
  std::free(mesh->colours);
  std::free(mesh->faces);
  std::free(mesh);
}

}  // extern "C"
