// Evidence sources on the wire: the belief rule's Source and v1::Source.
#pragma once

#include "read/belief.h"
#include "roar/v1/common.pb.h"

namespace roar::server {

// Wire value of a source.
v1::Source ToProto(Source source);
// Source of a wire value; false for SOURCE_UNSPECIFIED or unknown values.
bool FromProto(v1::Source source, Source* out);

}  // namespace roar::server
