#pragma once
// The network's building blocks as torch defines them, on column layouts:
// activations are C x P (one column per point), so a shared per-point layer is
// one GEMM W * X over all points.

#include <Eigen/Core>

namespace r3pm {

// torch.nn.Linear / Conv1d(kernel 1): weight [out, in], bias [out].
struct LinearLayer {
  Eigen::MatrixXf weight;
  Eigen::VectorXf bias;
  Eigen::Index in() const { return weight.cols(); }
  Eigen::Index out() const { return weight.rows(); }
};

// torch.nn.GroupNorm: statistics over the channels of a group x all columns.
struct GroupNormLayer {
  int groups = 1;
  Eigen::VectorXf gamma;  // per-channel scale ("weight" in torch)
  Eigen::VectorXf beta;   // per-channel shift ("bias" in torch)
  static constexpr float kEpsilon = 1e-5f;
};

// out = W * in + b (+ ReLU when `relu`), split over column blocks.
// `out` must be layer.out() x in.cols() and must not alias `in`.
void ApplyLinear(const LinearLayer& layer, const Eigen::Ref<const Eigen::MatrixXf>& in,
                 Eigen::Ref<Eigen::MatrixXf> out, bool relu, int threads);

// In place; the biased variance (divide by count), as torch. With `relu` the
// ReLU that follows every GroupNorm in ParamNet is folded into the same pass.
void ApplyGroupNorm(const GroupNormLayer& layer, Eigen::Ref<Eigen::MatrixXf> x, bool relu,
                    int threads);

void ApplyRelu(Eigen::Ref<Eigen::MatrixXf> x);

// The two halves of GroupNorm's statistics, for callers that reduce over point
// blocks themselves: per-channel sums over `count_per_channel` points give the
// group mean of every channel; then per-channel sums of (x - mean)^2 give the
// per-channel scale and shift that normalize (and apply gamma, beta).
void GroupNormMeans(const GroupNormLayer& layer, const Eigen::ArrayXf& channel_sums,
                    double count_per_channel, Eigen::ArrayXf& channel_mean);
void GroupNormScaleShift(const GroupNormLayer& layer, const Eigen::ArrayXf& channel_mean,
                         const Eigen::ArrayXf& centred_square_sums, double count_per_channel,
                         Eigen::ArrayXf& scale, Eigen::ArrayXf& shift);

// torch.nn.functional.softplus with its default threshold 20 (linear above it).
float Softplus(float x);

// How many threads a job of `flops` multiply-adds deserves: a thread start costs
// tens of microseconds, so small layers run on the calling thread.
int ThreadsFor(double flops, int threads);

}  // namespace r3pm
