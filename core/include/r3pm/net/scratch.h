#pragma once
// Grow-only matrix storage. Eigen's resize() reallocates whenever the element
// count changes; a worker that registers clouds of varying size would then pay a
// fresh multi-megabyte allocation (and its page faults) per request.

#include <Eigen/Core>

namespace r3pm {

class ScratchMatrix {
 public:
  using View = Eigen::Map<Eigen::MatrixXf, Eigen::AlignedMax>;

  // A rows x cols view of the storage; contents are unspecified. Grows only.
  View Shape(Eigen::Index rows, Eigen::Index cols) {
    if (storage_.size() < rows * cols) storage_.resize(rows * cols);
    return View(storage_.data(), rows, cols);
  }
  Eigen::Index capacity() const { return storage_.size(); }

 private:
  Eigen::VectorXf storage_;
};

}  // namespace r3pm
