// PNG files of snapshots (libpng): writing an RGB image, and reading one back.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "roar/exec/arm.h"

namespace roar::exec {

// Writes `image` as an 8-bit RGB PNG; INTERNAL names the file when it cannot be written.
absl::Status WritePng(const Image& image, const std::string& path);

// Reads an 8-bit RGB PNG (as WritePng writes them); NOT_FOUND or INVALID_ARGUMENT otherwise.
absl::StatusOr<Image> ReadPng(const std::string& path);

}  // namespace roar::exec
