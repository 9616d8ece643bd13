#include "client/channel.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

namespace r3pm::client {

std::string ServiceConfigJson(const ConnectionSettings& settings) {
  if (settings.load_balancing != "pick_first" && settings.load_balancing != "round_robin")
    throw std::invalid_argument("load balancing must be pick_first or round_robin, not '" +
                                settings.load_balancing + "'");
  if (settings.max_attempts < 1 || settings.max_attempts > 5)
    throw std::invalid_argument("max attempts must be in 1..5 (gRPC caps retries at 5)");
  nlohmann::json config = {
      {"loadBalancingConfig", {{{settings.load_balancing, nlohmann::json::object()}}}}};
  if (settings.max_attempts > 1) {
    config["methodConfig"] = {{{"name", {{{"service", "r3pm.v1.Registration"}}}},
                               {"retryPolicy",
                                {{"maxAttempts", settings.max_attempts},
                                 {"initialBackoff", "0.05s"},
                                 {"maxBackoff", "1s"},
                                 {"backoffMultiplier", 2},
                                 {"retryableStatusCodes", {"UNAVAILABLE"}}}}}};
  }
  return config.dump();
}

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionSettings& settings) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  args.SetServiceConfigJSON(ServiceConfigJson(settings));
  if (settings.max_attempts > 1) args.SetInt(GRPC_ARG_ENABLE_RETRIES, 1);
  return grpc::CreateCustomChannel(settings.target, grpc::InsecureChannelCredentials(), args);
}

}  // namespace r3pm::client
