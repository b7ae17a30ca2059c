#include "common/npy.h"

#include <cstring>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/file_io.h"

namespace dehp {
namespace {

constexpr char kMagic[] = "\x93NUMPY";

int ItemSize(const std::string& descr) {
  if (descr == "<f4") return 4;
  if (descr == "<f8" || descr == "<i8") return 8;
  return 0;
}

// Extracts the value text after 'key': in the header dict.
absl::StatusOr<std::string> HeaderField(absl::string_view header, absl::string_view key,
                                        const std::string& path) {
  const std::string quoted = absl::StrCat("'", key, "':");
  const size_t pos = header.find(quoted);
  if (pos == absl::string_view::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat("npy file '", path, "': header has no '", key, "' field"));
  }
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(header.substr(pos + quoted.size()));
  if (!rest.empty() && rest[0] == '(') {
    const size_t close = rest.find(')');
    if (close == absl::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrCat("npy file '", path, "': bad shape"));
    }
    return std::string(rest.substr(1, close - 1));
  }
  const size_t end = rest.find_first_of(",}");
  return std::string(absl::StripAsciiWhitespace(rest.substr(0, end)));
}

absl::Status Write(const std::string& path, const std::string& descr,
                   const std::vector<int64_t>& shape, const void* data) {
  std::string shape_text = absl::StrJoin(shape, ", ");
  if (shape.size() == 1) shape_text += ",";
  std::string header = absl::StrCat("{'descr': '", descr, "', 'fortran_order': False, 'shape': (",
                                    shape_text, "), }");
  // Pad so that the data starts on a 64-byte boundary; the header ends in '\n'.
  const size_t prefix = 6 + 2 + 4;
  while ((prefix + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out(kMagic, 6);
  out += '\x02';
  out += '\x00';
  const uint32_t len = static_cast<uint32_t>(header.size());
  out.append(reinterpret_cast<const char*>(&len), 4);
  out += header;
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  out.append(static_cast<const char*>(data), static_cast<size_t>(n) * ItemSize(descr));
  return WriteFileAtomic(path, out);
}

}  // namespace

int64_t NpyArray::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

absl::StatusOr<std::vector<float>> NpyArray::AsFloat() const {
  const int64_t n = num_elements();
  std::vector<float> out(static_cast<size_t>(n));
  if (descr == "<f4") {
    std::memcpy(out.data(), bytes.data(), out.size() * 4);
  } else if (descr == "<f8") {
    for (int64_t i = 0; i < n; ++i) {
      double v;
      std::memcpy(&v, bytes.data() + 8 * i, 8);
      out[i] = static_cast<float>(v);
    }
  } else {
    return absl::InvalidArgumentError(absl::StrCat("npy dtype ", descr, " is not a float type"));
  }
  return out;
}

absl::StatusOr<std::vector<int64_t>> NpyArray::AsInt64() const {
  if (descr != "<i8") {
    return absl::InvalidArgumentError(absl::StrCat("npy dtype ", descr, " is not int64"));
  }
  std::vector<int64_t> out(static_cast<size_t>(num_elements()));
  std::memcpy(out.data(), bytes.data(), out.size() * 8);
  return out;
}

absl::StatusOr<NpyArray> ReadNpy(const std::string& path) {
  absl::StatusOr<std::string> raw = ReadFile(path);
  if (!raw.ok()) return raw.status();
  const std::string& s = *raw;
  auto bad = [&path](absl::string_view why) {
    return absl::InvalidArgumentError(absl::StrCat("npy file '", path, "': ", why));
  };
  if (s.size() < 10 || s.compare(0, 6, kMagic, 6) != 0) return bad("not an .npy file");
  const int major = static_cast<unsigned char>(s[6]);
  size_t header_len;
  size_t offset;
  if (major == 1) {
    uint16_t len;
    std::memcpy(&len, s.data() + 8, 2);
    header_len = len;
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (s.size() < 12) return bad("truncated header");
    uint32_t len;
    std::memcpy(&len, s.data() + 8, 4);
    header_len = len;
    offset = 12;
  } else {
    return bad(absl::StrCat("unsupported format version ", major));
  }
  if (s.size() < offset + header_len) return bad("truncated header");
  const absl::string_view header(s.data() + offset, header_len);

  NpyArray arr;
  absl::StatusOr<std::string> descr = HeaderField(header, "descr", path);
  if (!descr.ok()) return descr.status();
  arr.descr = std::string(absl::StripSuffix(absl::StripPrefix(*descr, "'"), "'"));
  if (arr.descr == "|f4" || arr.descr == "=f4") arr.descr = "<f4";
  if (ItemSize(arr.descr) == 0) {
    return bad(absl::StrCat("unsupported dtype ", arr.descr, " (need float32, float64, int64)"));
  }
  absl::StatusOr<std::string> fortran = HeaderField(header, "fortran_order", path);
  if (!fortran.ok()) return fortran.status();
  if (*fortran != "False") return bad("Fortran-ordered arrays are not supported");
  absl::StatusOr<std::string> shape = HeaderField(header, "shape", path);
  if (!shape.ok()) return shape.status();
  for (absl::string_view part : absl::StrSplit(*shape, ',', absl::SkipWhitespace())) {
    int64_t d;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(part), &d) || d < 0) {
      return bad(absl::StrCat("bad shape entry '", part, "'"));
    }
    arr.shape.push_back(d);
  }
  const size_t want = static_cast<size_t>(arr.num_elements()) * ItemSize(arr.descr);
  if (s.size() - offset - header_len != want) {
    return bad(
        absl::StrCat("data is ", s.size() - offset - header_len, " bytes, shape needs ", want));
  }
  arr.bytes = s.substr(offset + header_len);
  return arr;
}

absl::Status WriteNpy(const std::string& path, const std::vector<int64_t>& shape,
                      const float* data) {
  return Write(path, "<f4", shape, data);
}
absl::Status WriteNpy(const std::string& path, const std::vector<int64_t>& shape,
                      const double* data) {
  return Write(path, "<f8", shape, data);
}
absl::Status WriteNpy(const std::string& path, const std::vector<int64_t>& shape,
                      const int64_t* data) {
  return Write(path, "<i8", shape, data);
}

}  // namespace dehp
