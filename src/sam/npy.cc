#include "sam/npy.h"

#include <stdexcept>

#include "core/atomic_file.h"

namespace crackscan::sam {

namespace {

std::string descr(torch::ScalarType t) {
  switch (t) {
    case torch::kFloat32: return "<f4";
    case torch::kFloat64: return "<f8";
    case torch::kFloat16: return "<f2";
    case torch::kInt32: return "<i4";
    case torch::kInt64: return "<i8";
    case torch::kUInt8: return "|u1";
    case torch::kBool: return "|b1";
    default: throw std::invalid_argument(std::string("npy: unsupported dtype ") + c10::toString(t));
  }
}

}  // namespace

std::string npyHeader(torch::ScalarType dtype, c10::IntArrayRef shape) {
  std::string dict = "{'descr': '" + descr(dtype) + "', 'fortran_order': False, 'shape': (";
  for (size_t i = 0; i < shape.size(); ++i) dict += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) dict += ",";
  dict += "), }";
  // magic(6) + version(2) + length(2) + dict + padding + '\n' = multiple of 64
  const size_t unpadded = 10 + dict.size() + 1;
  dict += std::string((64 - unpadded % 64) % 64, ' ') + "\n";
  if (dict.size() > 65535) throw std::invalid_argument("npy: header too long for format 1.0");
  std::string h = "\x93NUMPY";
  h += static_cast<char>(1);
  h += static_cast<char>(0);
  h += static_cast<char>(dict.size() & 0xff);
  h += static_cast<char>((dict.size() >> 8) & 0xff);
  return h + dict;
}

std::string npyBytes(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kCPU).contiguous();
  std::string out = npyHeader(c.scalar_type(), c.sizes());
  out.append(static_cast<const char*>(c.data_ptr()), static_cast<size_t>(c.numel()) * c.element_size());
  return out;
}

void writeNpy(const std::string& path, const torch::Tensor& t) { crackscan::writeFileAtomically(path, npyBytes(t)); }

}  // namespace crackscan::sam
