#include "torch_model.h"

#include <algorithm>
#include <cstring>

#include "r3pm/common/error.h"
#include "r3pm/net/local_context.h"

namespace r3pm::train {
namespace {

constexpr double kEps = 1e-5;  // as the Eigen runtime (and RPMNet's _EPS)

std::string Name(const std::string& prefix, size_t i) {
  return prefix + "." + std::to_string(i);
}

}  // namespace

R3pmNetTorch::R3pmNetTorch(const Architecture& architecture) : architecture_(architecture) {
  for (const TensorSpec& spec : architecture_.Tensors()) {
    torch::Tensor t = torch::zeros(spec.shape, torch::kFloat32);
    // torch forbids '.' in parameter names; the map keeps the architecture's names.
    std::string flat = spec.name;
    std::replace(flat.begin(), flat.end(), '.', '_');
    params_[spec.name] = register_parameter(flat, t);
  }
}

torch::Tensor R3pmNetTorch::LinearLayer(const torch::Tensor& x, const std::string& prefix) const {
  return torch::nn::functional::linear(x, params_.at(prefix + ".weight"),
                                       params_.at(prefix + ".bias"));
}

torch::Tensor LocalPairInputs(const torch::Tensor& points, int neighbors, double radius) {
  const int64_t b = points.size(0), n = points.size(1);
  const torch::Tensor cpu = points.detach().to(torch::kCPU).contiguous();
  torch::Tensor out = torch::empty({b, n, neighbors, kLocalPairInputs});
  for (int64_t i = 0; i < b; ++i) {
    // B x N x 3 row-major holds each cloud as the runtime's 3 x N column-major.
    const Points cloud = Eigen::Map<const Points>(cpu[i].data_ptr<float>(), 3, n);
    const Eigen::MatrixXf pairs = LocalPairFeatures(cloud, neighbors, static_cast<float>(radius));
    std::memcpy(out[i].data_ptr<float>(), pairs.data(),
                sizeof(float) * static_cast<size_t>(pairs.size()));
  }
  return out;
}

torch::Tensor R3pmNetTorch::LocalFeatures(const torch::Tensor& points) const {
  if (!architecture_.has_local_context()) return {};
  torch::Tensor h =
      LocalPairInputs(points, architecture_.local_neighbors, architecture_.local_radius);
  for (size_t i = 0; i + 1 < architecture_.local_widths.size(); ++i)
    h = torch::relu(LinearLayer(h, Name("local", i)));
  return std::get<0>(h.max(2));  // over the neighbours
}

torch::Tensor R3pmNetTorch::WithLocal(const torch::Tensor& phi, const torch::Tensor& local) {
  return local.defined() ? torch::cat({phi, local}, 2) : phi;
}

torch::Tensor R3pmNetTorch::Features(const torch::Tensor& points) const {
  return WithLocal(PhiFeatures(points), LocalFeatures(points));
}

torch::Tensor R3pmNetTorch::PhiFeatures(const torch::Tensor& points) const {
  torch::Tensor h = points;
  for (size_t i = 0; i + 1 < architecture_.phi_widths.size(); ++i)
    h = torch::relu(LinearLayer(h, Name("phi", i)));
  if (architecture_.global_feature == GlobalFeatureMode::kAdd)
    h = h + std::get<0>(h.max(1, /*keepdim=*/true));
  return h;
}

std::pair<torch::Tensor, torch::Tensor> R3pmNetTorch::MatchParameters(
    const torch::Tensor& source, const torch::Tensor& target) const {
  // Source padded with 0, target with 1, concatenated along the points.
  const auto b = source.size(0);
  torch::Tensor src = torch::cat({source, torch::zeros({b, source.size(1), 1})}, 2);
  torch::Tensor tgt = torch::cat({target, torch::ones({b, target.size(1), 1})}, 2);
  torch::Tensor h = torch::cat({src, tgt}, 1);  // B x (N+M) x 4
  for (size_t i = 0; i + 1 < architecture_.param_widths.size(); ++i) {
    h = LinearLayer(h, Name("param.conv", i));  // B x P x C
    const std::string norm = Name("param.norm", i);
    h = torch::group_norm(h.transpose(1, 2), architecture_.param_groups[i],
                          params_.at(norm + ".weight"), params_.at(norm + ".bias"), kEps)
            .transpose(1, 2);
    h = torch::relu(h);
  }
  h = std::get<0>(h.max(1));  // B x C
  for (size_t i = 0; i + 1 < architecture_.param_head.size(); ++i) {
    h = LinearLayer(h, Name("param.head", i));
    if (i + 2 < architecture_.param_head.size()) {
      const std::string norm = Name("param.head_norm", i);
      h = torch::relu(torch::group_norm(h, architecture_.param_head_groups[i],
                                        params_.at(norm + ".weight"), params_.at(norm + ".bias"),
                                        kEps));
    }
  }
  h = torch::softplus(h);
  return {h.select(1, 0), h.select(1, 1)};
}

torch::Tensor SinkhornLogDomain(const torch::Tensor& log_affinity, int iterations) {
  const auto n = log_affinity.size(1), m = log_affinity.size(2);
  torch::Tensor la = torch::constant_pad_nd(log_affinity, {0, 1, 0, 1}, 0.0);
  for (int it = 0; it < iterations; ++it) {
    // Rows (except the slack row) over all columns incl. slack.
    la = torch::cat(
        {la.slice(1, 0, n) - torch::logsumexp(la.slice(1, 0, n), 2, true), la.slice(1, n, n + 1)},
        1);
    // Columns (except the slack column) over all rows incl. slack.
    la = torch::cat(
        {la.slice(2, 0, m) - torch::logsumexp(la.slice(2, 0, m), 1, true), la.slice(2, m, m + 1)},
        2);
  }
  return la.slice(1, 0, n).slice(2, 0, m);
}

torch::Tensor WeightedKabsch(const torch::Tensor& source, const torch::Tensor& target,
                             const torch::Tensor& weights) {
  torch::Tensor w = weights.unsqueeze(2);
  w = w / (w.sum(1, true) + kEps);
  torch::Tensor ca = (source * w).sum(1, true);
  torch::Tensor cb = (target * w).sum(1, true);
  torch::Tensor cov = torch::matmul((source - ca).transpose(1, 2), (target - cb) * w);  // B x 3 x 3
  auto [u, s, vh] = torch::linalg_svd(cov, /*full_matrices=*/true);
  torch::Tensor v = vh.transpose(1, 2);
  torch::Tensor rot_pos = torch::matmul(v, u.transpose(1, 2));
  torch::Tensor flip = torch::ones({1, 1, 3}, source.options());
  flip.index_put_({0, 0, 2}, -1.0);
  torch::Tensor rot_neg = torch::matmul(v * flip, u.transpose(1, 2));
  torch::Tensor positive = (torch::linalg_det(rot_pos) > 0).view({-1, 1, 1});
  torch::Tensor rot = torch::where(positive, rot_pos, rot_neg);
  torch::Tensor t = cb.transpose(1, 2) - torch::matmul(rot, ca.transpose(1, 2));
  return torch::cat({rot, t}, 2);
}

torch::Tensor ApplyTransform(const torch::Tensor& transform, const torch::Tensor& points) {
  torch::Tensor r = transform.slice(2, 0, 3), t = transform.slice(2, 3, 4);
  return torch::matmul(points, r.transpose(1, 2)) + t.transpose(1, 2);
}

ForwardOutput R3pmNetTorch::Forward(const torch::Tensor& source, const torch::Tensor& target,
                                    int iterations) const {
  ForwardOutput out;
  out.target_local = LocalFeatures(target);
  out.target_features = WithLocal(PhiFeatures(target), out.target_local);
  const torch::Tensor target_sq = out.target_features.pow(2).sum(2);  // B x M
  // Local context does not depend on the pose: once, from the source as given.
  out.source_local = LocalFeatures(source);
  torch::Tensor moved = source;
  for (int it = 0; it < iterations; ++it) {
    IterationOutput step;
    std::tie(step.beta, step.alpha) = MatchParameters(moved, target);
    out.source_features = WithLocal(PhiFeatures(moved), out.source_local);
    // Eq. soft_matching: log m_jk = -beta (||F_xj - F_yk||^2 - alpha).
    torch::Tensor dist =
        out.source_features.pow(2).sum(2, true) + target_sq.unsqueeze(1) -
        2.0 * torch::matmul(out.source_features, out.target_features.transpose(1, 2));
    torch::Tensor log_affinity = -step.beta.view({-1, 1, 1}) * (dist - step.alpha.view({-1, 1, 1}));
    step.match = torch::exp(SinkhornLogDomain(log_affinity, architecture_.sinkhorn_iterations));
    // Eq. estimate corr, then the weighted SVD from the original source.
    torch::Tensor row = step.match.sum(2, true);
    torch::Tensor y_hat = torch::matmul(step.match, target) / (row + kEps);
    step.transform = WeightedKabsch(source, y_hat, row.squeeze(2));
    moved = ApplyTransform(step.transform.detach(), source);
    out.iterations.push_back(std::move(step));
  }
  return out;
}

Weights R3pmNetTorch::ToWeights() const {
  Weights w;
  w.architecture = architecture_;
  for (const TensorSpec& spec : architecture_.Tensors()) {
    torch::Tensor t = params_.at(spec.name).detach().to(torch::kCPU).contiguous();
    Tensor out;
    out.shape = spec.shape;
    out.values.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    w.tensors[spec.name] = std::move(out);
  }
  return w;
}

void R3pmNetTorch::LoadWeights(const Weights& weights) {
  if (const std::string diff = architecture_.Difference(weights.architecture); !diff.empty())
    throw Error(ErrorCode::kInvalidArgument,
                "weights do not match the trainer's architecture: " + diff);
  torch::NoGradGuard no_grad;
  for (const TensorSpec& spec : architecture_.Tensors()) {
    const auto it = weights.tensors.find(spec.name);
    if (it == weights.tensors.end())
      throw Error(ErrorCode::kInvalidArgument, "weights lack tensor '" + spec.name + "'");
    if (it->second.shape != spec.shape)
      throw Error(ErrorCode::kInvalidArgument, "tensor '" + spec.name + "' has the wrong shape");
    torch::Tensor src =
        torch::from_blob(const_cast<float*>(it->second.values.data()), spec.shape, torch::kFloat32);
    params_.at(spec.name).copy_(src);
  }
}

}  // namespace r3pm::train
