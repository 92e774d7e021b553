#include "enclose/sim/simulator.hpp"

#include <algorithm>
#include <cmath>

namespace enclose::sim {

namespace {

using Vec = Eigen::VectorXd;

// State vector layout for the continuous integrator: per robot [x, y, theta, vhat].
constexpr int kPerRobot = 4;

void unpack(const Vec& y, State& s) {
  for (std::size_t i = 0; i < s.pose.size(); ++i) {
    s.pose[i] = y.segment<3>(kPerRobot * i);
    s.vhat[i] = y[kPerRobot * i + 3];
  }
}

Vec pack(const State& s) {
  Vec y(kPerRobot * s.pose.size());
  for (std::size_t i = 0; i < s.pose.size(); ++i) {
    y.segment<3>(kPerRobot * i) = s.pose[i];
    y[kPerRobot * i + 3] = s.vhat[i];
  }
  return y;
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

class Loop {
 public:
  Loop(const Model& model, MeasurementSource& source, Observer& observer)
      : model_(model), source_(source), observer_(observer), scratch_(State::initial(model)) {}

  // Right-hand side of the closed loop: measurements and laws at (t, y), the
  // unicycle (1) and adaptive laws (20)-(21) as derivatives.
  void rhs(double t, const Vec& y, Vec& dy, std::vector<control::LawOutput>& law) {
    scratch_.t = t;
    unpack(y, scratch_);
    source_.measure(model_, scratch_, meas_);
    evaluate_laws(model_, t, scratch_.vhat, scratch_.pose, meas_, law);
    dy.resize(y.size());
    for (int i = 0; i < model_.n(); ++i) {
      const double th = scratch_.pose[i].z();
      dy.segment<4>(kPerRobot * i) << law[i].v * std::cos(th), law[i].v * std::sin(th), law[i].w,
          law[i].vhat_dot;
    }
    ++rhs_evaluations_;
  }

  void emit(double t, const std::vector<Eigen::Vector3d>& pose, const std::vector<double>& vhat,
            const std::vector<control::LawOutput>& law, bool is_output) {
    snap_.t = t;
    snap_.target = model_.target.position(t);
    snap_.pose = pose;
    snap_.vhat = vhat;
    snap_.law = law;
    snap_.truth.resize(pose.size());
    for (std::size_t i = 0; i < pose.size(); ++i)
      snap_.truth[i] = true_measurement(model_, pose[i], snap_.target);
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

  State run_continuous(const std::atomic<bool>* stop);
  State run_sampled(const std::atomic<bool>* stop);

 private:
  double output_time(long k) const { return k / model_.integrator.output_rate; }

  const Model& model_;
  MeasurementSource& source_;
  Observer& observer_;
  State scratch_;
  std::vector<Measurement> meas_;
  Snapshot snap_;
  std::int64_t rhs_evaluations_ = 0;
};

// Dormand-Prince 5(4) coefficients (Dormand & Prince 1980).
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
// Difference between the 5th- and the embedded 4th-order weights.
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                 e6 = 22.0 / 525, e7 = -1.0 / 40;

State Loop::run_continuous(const std::atomic<bool>* stop) {
  const IntegratorSpec& spec = model_.integrator;
  State state = State::initial(model_);
  const double T = model_.duration;
  Vec y = pack(state), k1, k2, k3, k4, k5, k6, k7, y_new, err;
  std::vector<control::LawOutput> law, law_new, law_out;
  rhs(0.0, y, k1, law);
  count_events(law, state);
  emit(0.0, state.pose, state.vhat, law, true);
  long next_out = 1;
  double t = 0.0, h = std::min(1e-3, spec.max_step);
  std::vector<Eigen::Vector3d> pose_out(model_.n());
  std::vector<double> vhat_out(model_.n());
  Vec y_out;

  while (t < T && !(stop && stop->load())) {
    const bool last = t + h >= T * (1 - 1e-14);
    if (last) h = T - t;
    k2.noalias() = y + h * (a21 * k1);
    rhs(t + c2 * h, k2, k2, law_new);
    k3.noalias() = y + h * (a31 * k1 + a32 * k2);
    rhs(t + c3 * h, k3, k3, law_new);
    k4.noalias() = y + h * (a41 * k1 + a42 * k2 + a43 * k3);
    rhs(t + c4 * h, k4, k4, law_new);
    k5.noalias() = y + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4);
    rhs(t + c5 * h, k5, k5, law_new);
    k6.noalias() = y + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5);
    rhs(t + h, k6, k6, law_new);
    y_new.noalias() = y + h * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    rhs(t + h, y_new, k7, law_new);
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
    while (next_out <= static_cast<long>(std::floor(T * spec.output_rate + 1e-9)) &&
           output_time(next_out) <= t_new + 1e-12) {
      const double to = std::min(output_time(next_out), T);
      const double th = (to - t) / h;
      const double h00 = (1 + 2 * th) * (1 - th) * (1 - th), h10 = th * (1 - th) * (1 - th);
      const double h01 = th * th * (3 - 2 * th), h11 = th * th * (th - 1);
      y_out = h00 * y + h10 * h * k1 + h01 * y_new + h11 * h * k7;
      for (int i = 0; i < model_.n(); ++i) {
        pose_out[i] = y_out.segment<3>(kPerRobot * i);
        vhat_out[i] = y_out[kPerRobot * i + 3];
      }
      // The command logged at an output time is the law at the interpolated state.
      scratch_.t = to;
      unpack(y_out, scratch_);
      source_.measure(model_, scratch_, meas_);
      evaluate_laws(model_, to, vhat_out, pose_out, meas_, law_out);
      emit(to, pose_out, vhat_out, law_out, true);
      ++next_out;
    }
    t = t_new;
    y.swap(y_new);
    k1.swap(k7);
    law.swap(law_new);
    unpack(y, state);
    state.t = t;
    ++state.steps;
    count_events(law, state);
    emit(t, state.pose, state.vhat, law, false);
    h *= std::min(5.0, std::max(0.2, 0.9 * std::pow(std::max(norm, 1e-10), -0.2)));
    h = std::min(h, spec.max_step);
  }
  state.rhs_evaluations = rhs_evaluations_;
  return state;
}

State Loop::run_sampled(const std::atomic<bool>* stop) {
  const IntegratorSpec& spec = model_.integrator;
  State state = State::initial(model_);
  const double T = model_.duration;
  const int substeps = spec.prediction_substeps;
  const double dt_law = 1.0 / (spec.control_rate * substeps);
  std::vector<control::LawOutput> law;
  std::vector<Measurement> meas, used;
  // Per robot, the target centre as last measured (sensor point + rho phi); between
  // frames the robot predicts its own phi and beta from odometry against it.
  std::vector<Eigen::Vector2d> anchor(model_.n());
  // Remark 6's inner heading loop: per robot, the (v, w) of each of the tick's
  // heading_substeps sub-intervals, closed on the robot's own heading.
  const int inner_steps = model_.heading_loop ? spec.heading_substeps : 1;
  const double dt_inner = dt_law / inner_steps;
  std::vector<std::vector<Eigen::Vector2d>> inner(model_.n(), std::vector<Eigen::Vector2d>(inner_steps));
  long tick = 0, next_out = 0;
  const long last_out = static_cast<long>(std::floor(T * spec.output_rate + 1e-9));
  const long last_tick = static_cast<long>(std::ceil(T / dt_law - 1e-9));
  while (!(stop && stop->load())) {
    const double t_tick = tick * dt_law;
    if (tick < last_tick) {
      state.t = t_tick;
      if (tick % substeps == 0) {
        // A measurement tick: a new frame from the source.
        source_.measure(model_, state, meas);
        used = meas;
        for (int i = 0; i < model_.n(); ++i) anchor[i] = measured_target_position(model_, state.pose[i], meas[i]);
      } else {
        // A prediction tick: own motion only; the neighbour's bearing stays as last received.
        for (int i = 0; i < model_.n(); ++i) {
          if (!meas[i].valid) continue;
          const Measurement p = true_measurement(model_, state.pose[i], anchor[i]);
          used[i].phi = p.phi;
          used[i].beta = p.beta;
          used[i].rho = p.rho;
          used[i].valid = p.valid;
        }
      }
      const std::vector<Measurement>* sent = source_.communicated(t_tick);
      evaluate_laws(model_, t_tick, state.vhat, state.pose, used, law, sent ? sent : &meas);
      ++rhs_evaluations_;
      ++state.steps;
      count_events(law, state);
      emit(t_tick, state.pose, state.vhat, law, false);
      if (inner_steps > 1) plan_inner_heading_loop(t_tick, dt_inner, state, law, inner);
    }
    const double t_next = std::min(T, (tick + 1) * dt_law);
    // Output samples inside [t_tick, t_next), then the advance to t_next, all exact arcs.
    double t = t_tick;
    auto advance_to = [&](double t_to) {
      for (int i = 0; i < model_.n(); ++i) {
        if (inner_steps > 1) {
          // Piecewise along the inner loop's sub-intervals [t_tick + k dt_inner, ...).
          for (double a = t; a < t_to;) {
            const int k = std::min(inner_steps - 1, static_cast<int>((a - t_tick) / dt_inner + 1e-9));
            const double b = std::min(t_to, t_tick + (k + 1) * dt_inner);
            state.pose[i] = advance_unicycle(state.pose[i], inner[i][k].x(), inner[i][k].y(), b - a);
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
    while (next_out <= last_out && output_time(next_out) < t_next - 1e-12) {
      advance_to(std::max(t, output_time(next_out)));
      emit(t, state.pose, state.vhat, law, true);
      ++next_out;
    }
    advance_to(t_next);
    ++tick;
    if (t_next >= T - 1e-12) {
      if (next_out <= last_out) emit(T, state.pose, state.vhat, law, true);
      break;
    }
  }
  state.rhs_evaluations = rhs_evaluations_;
  return state;
}

}  // namespace

State simulate(const Model& model, MeasurementSource& source, Observer& observer,
               const std::atomic<bool>* stop) {
  Loop loop(model, source, observer);
  return model.integrator.mode == TimeMode::continuous ? loop.run_continuous(stop)
                                                       : loop.run_sampled(stop);
}

}  // namespace enclose::sim
