#pragma once
// NumPy .npy files (format version 1.0) for numerical comparison with the Python reference:
// magic "\x93NUMPY", version 1.0, a little-endian uint16 header length, then a Python dict literal
// {'descr': '<f4', 'fortran_order': False, 'shape': (...), } padded with spaces and a newline so
// the data starts at a multiple of 64 bytes, then the C-order data.
#include <torch/torch.h>

#include <string>

namespace crackscan::sam {

/// The header (magic to newline) for a C-order array of `dtype` and `shape`.
std::string npyHeader(torch::ScalarType dtype, c10::IntArrayRef shape);
/// Whole file contents for a tensor (float32/float64/int32/int64/uint8/bool; copied to CPU, contiguous).
std::string npyBytes(const torch::Tensor& t);
/// Writes `t` to `path` atomically; throws naming the path on failure.
void writeNpy(const std::string& path, const torch::Tensor& t);

}  // namespace crackscan::sam
