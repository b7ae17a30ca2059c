// Loading protobuf text-format configs (configs/*.textproto). Unknown
// fields and syntax errors are errors that name the file, line and column.
#ifndef DEHP_COMMON_TEXT_CONFIG_H_
#define DEHP_COMMON_TEXT_CONFIG_H_

#include <string>

#include "absl/status/status.h"
#include "google/protobuf/message.h"

namespace dehp {

absl::Status ParseTextConfig(const std::string& text, const std::string& what,
                             google::protobuf::Message* out);
absl::Status LoadTextConfig(const std::string& path, google::protobuf::Message* out);
std::string ToTextConfig(const google::protobuf::Message& message);

}  // namespace dehp

#endif  // DEHP_COMMON_TEXT_CONFIG_H_
