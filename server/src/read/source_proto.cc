// Evidence sources between the belief rule's enum and the wire.
#include "read/source_proto.h"

namespace roar::server {

v1::Source ToProto(Source source) {
  switch (source) {
    case Source::kManual:
      return v1::SOURCE_MANUAL;
    case Source::kDomain:
      return v1::SOURCE_DOMAIN;
    case Source::kText:
      return v1::SOURCE_TEXT;
    case Source::kExecution:
      return v1::SOURCE_EXECUTION;
    case Source::kImport:
      return v1::SOURCE_IMPORT;
  }
  return v1::SOURCE_UNSPECIFIED;
}

bool FromProto(v1::Source source, Source* out) {
  switch (source) {
    case v1::SOURCE_MANUAL:
      *out = Source::kManual;
      return true;
    case v1::SOURCE_DOMAIN:
      *out = Source::kDomain;
      return true;
    case v1::SOURCE_TEXT:
      *out = Source::kText;
      return true;
    case v1::SOURCE_EXECUTION:
      *out = Source::kExecution;
      return true;
    case v1::SOURCE_IMPORT:
      *out = Source::kImport;
      return true;
    default:
      return false;
  }
}

}  // namespace roar::server
