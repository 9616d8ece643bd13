// Uploads cannot pin the service: stalled or slow uploads are ended with a status
// that names the limit, they hold no in-flight slot while they stall, one client
// address may hold only so many calls open, and a stream may be quiet between
// scans for as long as it likes.

#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <thread>

#include "client/scan_upload.h"
#include "process.h"
#include "test_world.h"

namespace r3pm::testing {
namespace {

using ::testing::HasSubstr;

// A Register call that sent its header and then nothing.
struct IdleUpload {
  grpc::ClientContext context;
  v1::RegistrationResult result;
  std::unique_ptr<grpc::ClientWriter<v1::ScanChunk>> writer;
};

std::unique_ptr<IdleUpload> OpenIdleUpload(v1::Registration::Stub& stub, const std::string& id) {
  auto call = std::make_unique<IdleUpload>();
  call->context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  call->writer = stub.Register(&call->context, &call->result);
  v1::ScanChunk chunk;
  *chunk.mutable_header() = Header(World().cad_id, id);
  EXPECT_TRUE(call->writer->Write(chunk));
  return call;
}

double OpenCalls() {
  return MetricsScrape(HttpGet(SharedServer().metrics_port(), "/metrics")).Value("r3pm_open_calls");
}

void WaitForOpenCalls(double at_least) {
  for (int i = 0; i < 500 && OpenCalls() < at_least; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GE(OpenCalls(), at_least);
}

void WaitUntilNoCallIsOpen() {
  for (int i = 0; i < 500 && OpenCalls() > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

TEST(UploadLimits, SixteenIdleUploadsHoldNoSlotAndEndAtTheIdleTimeout) {
  auto stub = NewStub(SharedAddress());
  std::vector<std::unique_ptr<IdleUpload>> idle;
  for (int i = 0; i < 16; ++i) idle.push_back(OpenIdleUpload(*stub, "idle-" + std::to_string(i)));
  WaitForOpenCalls(16);
  // More idle uploads than in-flight slots, and a complete scan still goes through.
  ASSERT_GT(16, kTestMaxInflight);
  {
    grpc::ClientContext context;
    v1::RegistrationResult result;
    const grpc::Status status =
        client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result);
    EXPECT_TRUE(status.ok()) << status.error_message();
  }
  const auto begin = std::chrono::steady_clock::now();
  for (auto& call : idle) {
    const grpc::Status status = call->writer->Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr("sent nothing for 2 s"));
  }
  // Ended by the server's idle timeout, long before the client's own deadline.
  EXPECT_LT(std::chrono::steady_clock::now() - begin, std::chrono::seconds(30));
  WaitUntilNoCallIsOpen();
  EXPECT_EQ(OpenCalls(), 0);
}

TEST(UploadLimits, OneClientAddressMayHoldOnlySoManyCallsOpen) {
  auto stub = NewStub(SharedAddress());
  std::vector<std::unique_ptr<IdleUpload>> idle;
  for (int i = 0; i < kTestMaxUploadsPerPeer; ++i)
    idle.push_back(OpenIdleUpload(*stub, "held-" + std::to_string(i)));
  WaitForOpenCalls(kTestMaxUploadsPerPeer);
  {
    grpc::ClientContext context;
    v1::RegistrationResult result;
    const grpc::Status status =
        client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr("--max-uploads-per-peer"));
  }
  for (auto& call : idle) {
    call->context.TryCancel();
    call->writer->Finish();
  }
  WaitUntilNoCallIsOpen();
  // Once they are gone, the same client is served again.
  grpc::ClientContext context;
  v1::RegistrationResult result;
  EXPECT_TRUE(
      client::RegisterScan(*stub, context, Header(World().cad_id), World().scan.points, &result)
          .ok());
}

TEST(UploadLimits, AScanTricklingInEndsAtTheUploadTimeLimit) {
  // A chunk every second: never idle for the 2 s timeout, still arriving at 6 s.
  auto stub = NewStub(SharedAddress());
  IdleUpload call;
  call.writer = stub->Register(&call.context, &call.result);
  const Points& points = World().scan.points;
  const auto begin = std::chrono::steady_clock::now();
  for (Eigen::Index i = 0; i < 20; ++i) {
    v1::ScanChunk chunk;
    if (i == 0) *chunk.mutable_header() = Header(World().cad_id, "trickle");
    chunk.set_points_xyz(reinterpret_cast<const char*>(points.col(i).data()), 3 * sizeof(float));
    if (!call.writer->Write(chunk)) break;  // the server ended the call
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
  const grpc::Status status = call.writer->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr("still arriving after 6 s"));
  EXPECT_LT(std::chrono::steady_clock::now() - begin, std::chrono::seconds(15));
}

TEST(UploadLimits, AStreamMayBeQuietBetweenScansButNotInTheMiddleOfOne) {
  auto stub = NewStub(SharedAddress());
  grpc::ClientContext context;
  auto stream = stub->RegisterStream(&context);
  const auto send_scan = [&](const std::string& id) {
    return client::ForEachScanChunk(Header(World().cad_id, id), World().scan.points, 500,
                                    [&](const v1::ScanChunk& c) { return stream->Write(c); });
  };
  v1::RegistrationResult result;
  ASSERT_TRUE(send_scan("first"));
  ASSERT_TRUE(stream->Read(&result));
  EXPECT_FALSE(result.has_failure()) << result.failure().message();
  // Longer than the idle timeout between two parts on the line.
  std::this_thread::sleep_for(kTestUploadIdleTimeout + std::chrono::milliseconds(1000));
  ASSERT_TRUE(send_scan("second"));
  ASSERT_TRUE(stream->Read(&result));
  EXPECT_FALSE(result.has_failure()) << result.failure().message();
  EXPECT_EQ(result.request_id(), "second");
  // Half a scan, then silence: the stream ends.
  v1::ScanChunk half;
  *half.mutable_header() = Header(World().cad_id, "half");
  half.set_points_xyz(reinterpret_cast<const char*>(World().scan.points.data()),
                      300 * 3 * sizeof(float));
  ASSERT_TRUE(stream->Write(half));
  EXPECT_FALSE(stream->Read(&result));
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr("sent nothing"));
}

}  // namespace
}  // namespace r3pm::testing
