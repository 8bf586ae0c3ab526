#include "learning/rl/gae.h"

#include "core/base/check.h"

namespace evb::rl {

GaeResult ComputeGae(const Vector& rewards, const Vector& values, const Vector& bootstrap,
                     const std::vector<StepEnd>& ends, double gamma, double lambda) {
  const Eigen::Index n = rewards.size();
  EVB_THROW_UNLESS(values.size() == n && bootstrap.size() == n && static_cast<Eigen::Index>(ends.size()) == n,
                   "GAE needs rewards, values, bootstrap values and ends of one length, got "
                       << n << ", " << values.size() << ", " << bootstrap.size() << " and " << ends.size());
  EVB_THROW_UNLESS(gamma >= 0 && gamma <= 1 && lambda >= 0 && lambda <= 1,
                   "GAE gamma and lambda must lie in [0, 1], got " << gamma << " and " << lambda);
  EVB_THROW_UNLESS(
      n == 0 || ends.back() != StepEnd::kNone,
      "the batch's last step is marked as continuing; mark it kTruncated and give its bootstrap value");
  GaeResult out;
  out.advantages.resize(n);
  double next_advantage = 0.0;
  for (Eigen::Index t = n - 1; t >= 0; --t) {
    // delta_t with the segment's next value: V(s_{t+1}), the bootstrap, or 0 after termination
    double next_value = 0.0;
    switch (ends[t]) {
      case StepEnd::kNone:
        next_value = values[t + 1];
        break;
      case StepEnd::kTerminated:
        next_value = 0.0;
        break;
      case StepEnd::kTruncated:
        next_value = bootstrap[t];
        break;
    }
    if (ends[t] != StepEnd::kNone) next_advantage = 0.0;
    const double delta = rewards[t] + gamma * next_value - values[t];
    // A_t = delta_t + gamma lambda A_{t+1}, restarted at every segment end
    next_advantage = delta + gamma * lambda * next_advantage;
    out.advantages[t] = next_advantage;
  }
  out.returns = out.advantages + values;
  return out;
}

}  // namespace evb::rl
