// The client-side credential flags shared by dehp-actor and `dehp status`
// (--tls_ca, --tls_cert, --tls_key, --tls_server_name, --token_file).
#ifndef DEHP_ACTOR_CLIENT_SECURITY_FLAGS_H_
#define DEHP_ACTOR_CLIENT_SECURITY_FLAGS_H_

#include "actor/client/learner_client.h"

namespace dehp::actor {

ClientSecurityOptions ClientSecurityFromFlags();

}  // namespace dehp::actor

#endif  // DEHP_ACTOR_CLIENT_SECURITY_FLAGS_H_
