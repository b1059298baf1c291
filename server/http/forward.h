// Forwarding a request to the node of a cluster that holds its task (docs/ops.md, "Running a
// cluster"): the owner's answer — status, body, the headers a client reads — becomes this node's,
// so robots keep one address and never learn the topology.
//
// A forwarded request carries kForwardedBy; a node never forwards such a request again (two
// nodes that each believe the other holds a task answer 503 instead of passing it round), and
// its refusal says kNotHere so that the forwarder forgets what it believed.
//
// Thread safety: Forward may run on any number of threads at once.
#pragma once

#include <httplib.h>

#include <string>
#include <string_view>

#include "server/http/exchange.h"

namespace a3p::server {

inline constexpr std::string_view kForwardedBy = "A3P-Forwarded-By";
inline constexpr std::string_view kNotHere = "A3P-Not-Here";

struct ForwardOptions {
  std::string node;        // this node's name, in kForwardedBy
  double connect_s = 1.0;  // a node that does not accept within this is taken for dead
  // How long the owner may take to answer. A node paused or cut off for longer than its lease
  // holds the task no more, so waiting past the lease and a query's budget gains nothing.
  double answer_s = 30.0;
};

// Sends `req` (its body: `body`, as the dispatcher read it) to `url` and puts the answer in
// `reply`. False when `url` is not the task's node after all: it did not answer (`reply` is then
// a 503), or it said kNotHere.
bool Forward(const std::string& url, const httplib::Request& req, const std::string& body,
             const ForwardOptions& options, Reply& reply);

}  // namespace a3p::server
