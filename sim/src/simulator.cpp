#include "enclose/sim/simulator.hpp"

#include <algorithm>
#include <cmath>

#include "enclose/sim/dynamics.hpp"
#include "enclose/sim/laws.hpp"

namespace enclose::sim {

namespace {

using Vec = Eigen::VectorXd;

// State vector layout for the continuous integrator: per robot [x, y, theta, vhat].
constexpr int kPerRobot = 4;

void unpack(const Vec& y, std::vector<Eigen::Vector3d>& pose, std::vector<double>& vhat) {
  const std::size_t n = static_cast<std::size_t>(y.size() / kPerRobot);
  pose.resize(n);
  vhat.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    pose[i] = y.segment<3>(kPerRobot * i);
    vhat[i] = y[kPerRobot * i + 3];
  }
}

void pack(const State& s, Vec& y) {
  y.resize(kPerRobot * s.pose.size());
  for (std::size_t i = 0; i < s.pose.size(); ++i) {
    y.segment<3>(kPerRobot * i) = s.pose[i];
    y[kPerRobot * i + 3] = s.vhat[i];
  }
}

void count_events(const std::vector<control::LawOutput>& law, State& s) {
  for (std::size_t i = 0; i < law.size(); ++i) {
    s.events[i].guard_radial += law[i].radial_guarded;
    s.events[i].guard_alpha += law[i].alpha_guarded;
    s.events[i].guard_heading += law[i].heading_guarded;
    s.events[i].invalid_measurement += law[i].invalid_input;
    s.events[i].saturated += law[i].saturated;
  }
}

/// One step's worker: the scratch buffers a step needs, reused across the steps of a run.
class Stepper {
 public:
  Stepper(const Model& model, MeasurementSource& source, Observer& observer)
      : model_(model), source_(source), observer_(observer) {}

  bool step(State& state) {
    if (state.stepper.finished) return false;
    if (model_.integrator.mode == TimeMode::continuous)
      step_continuous(state);
    else
      step_sampled(state);
    return true;
  }

 private:
  // Right-hand side of the closed loop: measurements and laws at (t, y), the
  // unicycle (1) and adaptive laws (20)-(21) as derivatives.
  void rhs(State& state, double t, const Vec& y, Vec& dy, std::vector<control::LawOutput>& law) {
    unpack(y, pose_, vhat_);
    source_.measure(model_, t, pose_, state.source.get(), meas_);
    evaluate_laws(model_, t, vhat_, pose_, meas_, law);
    dy.resize(y.size());
    for (int i = 0; i < model_.n(); ++i) {
      const double th = pose_[i].z();
      dy.segment<4>(kPerRobot * i) << law[i].v * std::cos(th), law[i].v * std::sin(th), law[i].w, law[i].vhat_dot;
    }
    ++state.rhs_evaluations;
  }

  void emit(double t, const std::vector<Eigen::Vector3d>& pose, const std::vector<double>& vhat,
            const std::vector<control::LawOutput>& law, bool is_output) {
    snap_.t = t;
    snap_.target = model_.target.position(t);
    snap_.pose = pose;
    snap_.vhat = vhat;
    snap_.law = law;
    snap_.truth.resize(pose.size());
    for (std::size_t i = 0; i < pose.size(); ++i) snap_.truth[i] = true_measurement(model_, pose[i], snap_.target);
    snap_.errors = formation_errors(model_, t, snap_.truth);
    snap_.is_output = is_output;
    observer_.observe(model_, snap_);
  }

  // The inner loop's commands for one tick: the tick's own command first, then the
  // heading loop closed again on the heading each sub-interval ends at (the robot's
  // odometry), the outer terms held. Deterministic, so planned ahead of the advance.
  void plan_inner_heading_loop(double t_tick, double dt_inner, const State& state,
                               const std::vector<control::LawOutput>& law,
                               std::vector<std::vector<Eigen::Vector2d>>& inner) const {
    for (int i = 0; i < model_.n(); ++i) {
      Eigen::Vector3d pose = state.pose[i];
      for (std::size_t k = 0; k < inner[i].size(); ++k) {
        control::LawOutput cmd = law[i];
        if (k > 0) {
          cmd = control::heading_command(model_.robots[i].law, law[i], t_tick + k * dt_inner, pose.z());
          limit_command(model_, cmd);
        }
        inner[i][k] = {cmd.v, cmd.w};
        pose = advance_unicycle(pose, cmd.v, cmd.w, dt_inner);
      }
    }
  }

  void step_continuous(State& state);
  void step_sampled(State& state);

  double output_time(long k) const { return k / model_.integrator.output_rate; }

  const Model& model_;
  MeasurementSource& source_;
  Observer& observer_;
  // Scratch, reused: the state at a stage, the stages, the laws at a trial.
  std::vector<Eigen::Vector3d> pose_;
  std::vector<double> vhat_;
  std::vector<BearingMeasurement> meas_;
  Vec y_, k2_, k3_, k4_, k5_, k6_, k7_, y_new_, err_, y_out_;
  std::vector<control::LawOutput> law_new_, law_out_;
  std::vector<Eigen::Vector3d> pose_out_;
  std::vector<double> vhat_out_;
  Snapshot snap_;
};

// Dormand-Prince 5(4) coefficients (Dormand & Prince 1980).
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176, a65 = -5103.0 / 18656;
constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
// Difference between the 5th- and the embedded 4th-order weights.
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525,
                 e7 = -1.0 / 40;

void Stepper::step_continuous(State& state) {
  const IntegratorSpec& spec = model_.integrator;
  StepperState& st = state.stepper;
  const double T = model_.duration;
  Vec& k1 = st.slope;
  Vec &y = y_, &k2 = k2_, &k3 = k3_, &k4 = k4_, &k5 = k5_, &k6 = k6_, &k7 = k7_, &y_new = y_new_, &err = err_;
  pack(state, y);
  if (!st.started) {
    st.started = true;
    rhs(state, 0.0, y, k1, st.law);
    count_events(st.law, state);
    emit(0.0, state.pose, state.vhat, st.law, true);
    st.next_output = 1;
    st.h = std::min(1e-3, spec.max_step);
  }
  double t = state.t, h = st.h;
  const long last_out = static_cast<long>(std::floor(T * spec.output_rate + 1e-9));
  while (t < T) {
    const bool last = t + h >= T * (1 - 1e-14);
    if (last) h = T - t;
    k2.noalias() = y + h * (a21 * k1);
    rhs(state, t + c2 * h, k2, k2, law_new_);
    k3.noalias() = y + h * (a31 * k1 + a32 * k2);
    rhs(state, t + c3 * h, k3, k3, law_new_);
    k4.noalias() = y + h * (a41 * k1 + a42 * k2 + a43 * k3);
    rhs(state, t + c4 * h, k4, k4, law_new_);
    k5.noalias() = y + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4);
    rhs(state, t + c5 * h, k5, k5, law_new_);
    k6.noalias() = y + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5);
    rhs(state, t + h, k6, k6, law_new_);
    y_new.noalias() = y + h * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    rhs(state, t + h, y_new, k7, law_new_);
    err.noalias() = h * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
    double norm = 0.0;
    for (Eigen::Index j = 0; j < y.size(); ++j) {
      const double sc = spec.atol + spec.rtol * std::max(std::abs(y[j]), std::abs(y_new[j]));
      norm += (err[j] / sc) * (err[j] / sc);
    }
    norm = std::sqrt(norm / y.size());
    if (!std::isfinite(norm)) norm = 1e10;  // shrink hard on a non-finite trial
    if (norm > 1.0) {
      ++state.rejected_steps;
      h *= std::max(0.2, 0.9 * std::pow(norm, -0.2));
      continue;
    }
    // Accepted: resample the output grid inside (t, t+h] by cubic Hermite
    // interpolation on the step's end values and slopes (k1, k7).
    const double t_new = last ? T : t + h;
    while (st.next_output <= last_out && output_time(st.next_output) <= t_new + 1e-12) {
      const double to = std::min(output_time(st.next_output), T);
      const double th = (to - t) / h;
      const double h00 = (1 + 2 * th) * (1 - th) * (1 - th), h10 = th * (1 - th) * (1 - th);
      const double h01 = th * th * (3 - 2 * th), h11 = th * th * (th - 1);
      y_out_ = h00 * y + h10 * h * k1 + h01 * y_new + h11 * h * k7;
      unpack(y_out_, pose_out_, vhat_out_);
      // The command logged at an output time is the law at the interpolated state.
      source_.measure(model_, to, pose_out_, state.source.get(), meas_);
      evaluate_laws(model_, to, vhat_out_, pose_out_, meas_, law_out_);
      emit(to, pose_out_, vhat_out_, law_out_, true);
      ++st.next_output;
    }
    t = t_new;
    k1.swap(k7);
    st.law.swap(law_new_);
    unpack(y_new, state.pose, state.vhat);
    state.t = t;
    ++state.steps;
    count_events(st.law, state);
    emit(t, state.pose, state.vhat, st.law, false);
    h *= std::min(5.0, std::max(0.2, 0.9 * std::pow(std::max(norm, 1e-10), -0.2)));
    st.h = std::min(h, spec.max_step);
    break;
  }
  st.finished = !(state.t < T);
}

void Stepper::step_sampled(State& state) {
  const IntegratorSpec& spec = model_.integrator;
  StepperState& st = state.stepper;
  const double T = model_.duration;
  const int n = model_.n();
  const int substeps = spec.prediction_substeps;
  const double dt_law = 1.0 / (spec.control_rate * substeps);
  // Remark 6's inner heading loop: per robot, the (v, w) of each of the tick's
  // heading_substeps sub-intervals, closed on the robot's own heading.
  const int inner_steps = model_.heading_loop ? spec.heading_substeps : 1;
  const double dt_inner = dt_law / inner_steps;
  if (!st.started) {
    st.started = true;
    // Per robot, the target centre as last measured (sensor point + rho phi); between
    // frames the robot predicts its own phi and beta from odometry against it.
    st.anchor.assign(n, Eigen::Vector2d::Zero());
    st.inner.assign(n, std::vector<Eigen::Vector2d>(inner_steps));
  }
  const long last_out = static_cast<long>(std::floor(T * spec.output_rate + 1e-9));
  const long last_tick = static_cast<long>(std::ceil(T / dt_law - 1e-9));
  const double t_tick = st.tick * dt_law;
  std::vector<control::LawOutput>& law = st.law;
  if (st.tick < last_tick) {
    state.t = t_tick;
    if (st.tick % substeps == 0) {
      // A measurement tick: a new frame from the source.
      source_.measure(model_, t_tick, state.pose, state.source.get(), st.measured);
      st.used = st.measured;
      for (int i = 0; i < n; ++i) st.anchor[i] = measured_target_position(model_, state.pose[i], st.measured[i]);
    } else {
      // A prediction tick: own motion only; the neighbour's bearing stays as last received.
      for (int i = 0; i < n; ++i) {
        if (!st.measured[i].valid) continue;
        const BearingMeasurement p = true_measurement(model_, state.pose[i], st.anchor[i]);
        st.used[i].phi = p.phi;
        st.used[i].beta = p.beta;
        st.used[i].rho = p.rho;
        st.used[i].valid = p.valid;
      }
    }
    const std::vector<BearingMeasurement>* sent = source_.communicated(t_tick, state.source.get());
    evaluate_laws(model_, t_tick, state.vhat, state.pose, st.used, law, sent ? sent : &st.measured);
    ++state.rhs_evaluations;
    ++state.steps;
    count_events(law, state);
    emit(t_tick, state.pose, state.vhat, law, false);
    if (inner_steps > 1) plan_inner_heading_loop(t_tick, dt_inner, state, law, st.inner);
  }
  const double t_next = std::min(T, (st.tick + 1) * dt_law);
  // Output samples inside [t_tick, t_next), then the advance to t_next, all exact arcs.
  double t = t_tick;
  auto advance_to = [&](double t_to) {
    for (int i = 0; i < n; ++i) {
      if (inner_steps > 1) {
        // Piecewise along the inner loop's sub-intervals [t_tick + k dt_inner, ...).
        for (double a = t; a < t_to;) {
          const int k = std::min(inner_steps - 1, static_cast<int>((a - t_tick) / dt_inner + 1e-9));
          const double b = std::min(t_to, t_tick + (k + 1) * dt_inner);
          state.pose[i] = advance_unicycle(state.pose[i], st.inner[i][k].x(), st.inner[i][k].y(), b - a);
          if (b <= a) break;
          a = b;
        }
      } else {
        state.pose[i] = advance_unicycle(state.pose[i], law[i].v, law[i].w, t_to - t);
      }
      state.vhat[i] += law[i].vhat_dot * (t_to - t);
    }
    t = t_to;
    state.t = t;
  };
  while (st.next_output <= last_out && output_time(st.next_output) < t_next - 1e-12) {
    advance_to(std::max(t, output_time(st.next_output)));
    emit(t, state.pose, state.vhat, law, true);
    ++st.next_output;
  }
  advance_to(t_next);
  ++st.tick;
  if (t_next >= T - 1e-12) {
    if (st.next_output <= last_out) {
      emit(T, state.pose, state.vhat, law, true);
      ++st.next_output;
    }
    st.finished = true;
  }
}

}  // namespace

bool step(const Model& model, State& state, MeasurementSource& source, Observer& observer) {
  return Stepper(model, source, observer).step(state);
}

State simulate(const Model& model, State state, MeasurementSource& source, Observer& observer,
               const std::atomic<bool>* stop) {
  Stepper stepper(model, source, observer);
  while (!(stop && stop->load()) && stepper.step(state)) {}
  return state;
}

State simulate(const Model& model, MeasurementSource& source, Observer& observer, const std::atomic<bool>* stop) {
  return simulate(model, State::initial(model, source), source, observer, stop);
}

}  // namespace enclose::sim
