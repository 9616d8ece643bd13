// The bearer-token check: without the token, or with a wrong one, every r3pm.v1
// method answers UNAUTHENTICATED saying why; with it the service works; health
// answers without it (probes carry no token); reflection is not offered.

#include "server/bearer_token.h"

#include <gmock/gmock.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <fstream>
#include <future>

#include "process.h"
#include "r3pm/common/error.h"
#include "security_fixtures.h"
#include "server/registration_service.h"
#include "test_world.h"
#ifdef R3PM_TEST_REFLECTION
#include "src/proto/grpc/reflection/v1alpha/reflection.grpc.pb.h"
#endif

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

class BearerToken : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server::ServerConfig plain = SecuredConfig();
    plain.auth_token = kTestToken;  // as from R3PM_AUTH_TOKEN
    plain_server_ = StartSecuredServer(plain).release();
    server::ServerConfig tls = SecuredConfig();
    tls.tls_cert = Certificates().server_cert;
    tls.tls_key = Certificates().server_key;
    tls.auth_token_file = World().dir / "token-file";
    std::ofstream(tls.auth_token_file) << "  " << kTestToken << "\n";  // whitespace is dropped
    std::filesystem::permissions(tls.auth_token_file, std::filesystem::perms::owner_read |
                                                          std::filesystem::perms::owner_write);
    tls_server_ = StartSecuredServer(tls).release();
  }
  static void TearDownTestSuite() {
    delete plain_server_;
    delete tls_server_;
  }
  static client::ConnectionSettings WithToken(const server::R3pmServer& server, bool tls,
                                              const std::string& token = kTestToken) {
    client::ConnectionSettings settings = Connect(server, tls);
    settings.token = token;
    return settings;
  }
  static void ExpectUnauthenticated(const grpc::Status& status, const std::string& says) {
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(says));
  }
  static server::R3pmServer* plain_server_;
  static server::R3pmServer* tls_server_;
};

server::R3pmServer* BearerToken::plain_server_ = nullptr;
server::R3pmServer* BearerToken::tls_server_ = nullptr;

TEST_F(BearerToken, MissingTokenIsUnauthenticated) {
  for (bool tls : {false, true}) {
    const auto& server = tls ? *tls_server_ : *plain_server_;
    ExpectUnauthenticated(ListCadModels(Connect(server, tls)), "requires a bearer token");
    ExpectUnauthenticated(RegisterSample(Connect(server, tls)), "requires a bearer token");
  }
}

TEST_F(BearerToken, WrongTokenIsUnauthenticated) {
  for (bool tls : {false, true}) {
    const auto& server = tls ? *tls_server_ : *plain_server_;
    const std::string almost = std::string(kTestToken).substr(0, 31) + "0";
    ExpectUnauthenticated(ListCadModels(WithToken(server, tls, almost)), "not valid");
    ExpectUnauthenticated(RegisterSample(WithToken(server, tls, std::string(kTestToken) + "0")),
                          "not valid");
  }
}

TEST_F(BearerToken, RightTokenIsServedOverPlaintextAndTls) {
  for (bool tls : {false, true}) {
    const auto& server = tls ? *tls_server_ : *plain_server_;
    int models = 0;
    const grpc::Status list = ListCadModels(WithToken(server, tls), &models);
    ASSERT_TRUE(list.ok()) << list.error_message();
    EXPECT_EQ(models, static_cast<int>(World().library.size()));
    double fitness = 0;
    const grpc::Status registration = RegisterSample(WithToken(server, tls), &fitness);
    ASSERT_TRUE(registration.ok()) << registration.error_message();
    EXPECT_GT(fitness, 0);
  }
}

TEST_F(BearerToken, OtherSchemesAreUnauthenticatedAndBearerIsCaseInsensitive) {
  auto stub = NewStub(LoopbackAddress(*plain_server_));
  const auto list_with = [&](const std::string& authorization) {
    grpc::ClientContext context;
    context.AddMetadata("authorization", authorization);
    v1::ListCadModelsResponse response;
    return stub->ListCadModels(&context, {}, &response);
  };
  ExpectUnauthenticated(list_with(std::string("Basic ") + kTestToken), "'Bearer <token>'");
  ExpectUnauthenticated(list_with(kTestToken), "'Bearer <token>'");
  EXPECT_TRUE(list_with(std::string("bearer ") + kTestToken).ok());
  EXPECT_TRUE(list_with(std::string("BEARER ") + kTestToken).ok());
}

TEST_F(BearerToken, HealthAnswersWithoutToken) {
  for (bool tls : {false, true}) {
    for (const std::string service : {"", "r3pm.v1.Registration"}) {
      bool serving = false;
      const grpc::Status status =
          CheckHealth(Connect(tls ? *tls_server_ : *plain_server_, tls), service, &serving);
      EXPECT_TRUE(status.ok()) << status.error_message();
      EXPECT_TRUE(serving) << "service '" << service << "'";
    }
  }
}

// Every method the API has, called with no token: a method added later without
// the check fails here.
TEST_F(BearerToken, EveryRegistrationMethodRequiresTheToken) {
  const auto* service = v1::ScanChunk::descriptor()->file()->FindServiceByName("Registration");
  ASSERT_NE(service, nullptr);
  ASSERT_GE(service->method_count(), 4);
  grpc::GenericStub stub(
      grpc::CreateChannel(LoopbackAddress(*plain_server_), grpc::InsecureChannelCredentials()));
  for (int i = 0; i < service->method_count(); ++i) {
    const std::string method = "/" + service->full_name() + "/" + service->method(i)->name();
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::Slice empty_message("");  // every request message type parses from no bytes
    grpc::ByteBuffer request(&empty_message, 1), response;
    std::promise<grpc::Status> done;
    // One empty message and a half-close: enough for any kind of method to answer.
    stub.UnaryCall(&context, method, {}, &request, &response,
                   [&done](grpc::Status status) { done.set_value(std::move(status)); });
    const grpc::Status status = done.get_future().get();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED)
        << method << ": " << status.error_message();
  }
}

TEST(BearerTokenLimit, WrongTokensAreCountedByMethodAndAnAddressThatGuessesIsShutOut) {
  // A server of its own: the lock-out would shut the other tests' address out too.
  server::ServerConfig config = SecuredConfig();
  config.auth_token = kTestToken;
  config.metrics_address = "127.0.0.1:0";
  const std::unique_ptr<server::R3pmServer> guarded = StartSecuredServer(config);
  client::ConnectionSettings wrong = Connect(*guarded, false);
  wrong.token = std::string(kTestToken).substr(0, 31) + "x";
  for (int i = 0; i < server::kMaxAuthFailures; ++i)
    EXPECT_EQ(ListCadModels(wrong).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(RegisterSample(wrong).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  // Now even the right token is refused from this address, for the rest of the window.
  client::ConnectionSettings right = Connect(*guarded, false);
  right.token = kTestToken;
  const grpc::Status locked = ListCadModels(right);
  EXPECT_EQ(locked.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(locked.error_message(), HasSubstr("too many calls with a wrong or missing token"));
  const MetricsScrape scrape(HttpGet(guarded->metrics_port(), "/metrics"));
  EXPECT_EQ(scrape.Value("r3pm_auth_failures_total", {{"method", "ListCadModels"}}),
            server::kMaxAuthFailures + 1);
  EXPECT_EQ(scrape.Value("r3pm_auth_failures_total", {{"method", "Register"}}), 1);
  EXPECT_EQ(scrape.Value("r3pm_requests_total",
                         {{"method", "ListCadModels"}, {"code", "UNAUTHENTICATED"}}),
            server::kMaxAuthFailures + 1);
}

TEST(BearerTokenCheck, ComparesTheWholeToken) {
  const server::BearerTokenCheck check(kTestToken);
  const auto status_for = [&](const std::string& value) {
    const std::string key = "authorization";
    std::multimap<grpc::string_ref, grpc::string_ref> metadata;
    metadata.emplace(grpc::string_ref(key), grpc::string_ref(value));
    return check.Check(metadata).error_code();
  };
  EXPECT_EQ(status_for(std::string("Bearer ") + kTestToken), grpc::StatusCode::OK);
  EXPECT_EQ(status_for("Bearer "), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(status_for(std::string("Bearer ") + std::string(kTestToken).substr(1)),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(check.Check({}).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(server::BearerTokenCheck().Check({}).ok());  // no token required
}

TEST(BearerTokenCheck, BadTokenSettingsAreRefusedNamingTheSource) {
  const auto error_for = [](const server::ServerConfig& config) -> std::string {
    try {
      server::LoadBearerToken(config);
      return "";
    } catch (const Error& e) {
      return e.what();
    }
  };
  server::ServerConfig config;
  EXPECT_EQ(server::LoadBearerToken(config), "");
  config.auth_token = "short";
  EXPECT_THAT(error_for(config), HasSubstr("R3PM_AUTH_TOKEN has 5 characters; at least 16"));
  config.auth_token = std::string(kTestToken) + "\x01" + "tail";
  EXPECT_THAT(error_for(config), HasSubstr("not printable ASCII"));
  config.auth_token = std::string(kTestToken) + " with space";
  EXPECT_THAT(error_for(config), HasSubstr("not printable ASCII"));
  config.auth_token.clear();
  config.auth_token_file = World().dir / "no-such-token";
  EXPECT_THAT(error_for(config), HasSubstr("bearer token file (--auth-token-file) '" +
                                           config.auth_token_file.string() + "': no such file"));
  config.auth_token_file = World().dir / "blank-token";
  std::ofstream(config.auth_token_file) << "\n\n";
  EXPECT_THAT(error_for(config), HasSubstr("'" + config.auth_token_file.string() + "' has 0"));
  config.auth_token = kTestToken;
  EXPECT_THAT(error_for(config), HasSubstr("given twice"));
}

#ifdef R3PM_TEST_REFLECTION
TEST_F(BearerToken, ReflectionIsNotOfferedWhenATokenIsRequired) {
  auto stub = grpc::reflection::v1alpha::ServerReflection::NewStub(
      grpc::CreateChannel(LoopbackAddress(*plain_server_), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  auto stream = stub->ServerReflectionInfo(&context);
  grpc::reflection::v1alpha::ServerReflectionRequest request;
  request.set_list_services("");
  stream->Write(request);
  stream->WritesDone();
  grpc::reflection::v1alpha::ServerReflectionResponse response;
  EXPECT_FALSE(stream->Read(&response));
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::UNIMPLEMENTED);
}
#endif

}  // namespace
}  // namespace r3pm::testing
