// OMPL planners on a 2-D C-space bitmap, run the way OMPL's users run them: a state is
// checked by one array lookup, motions by OMPL's DiscreteMotionValidator at a fixed
// step, the path-length objective, each planner's default parameters, and the solution
// handed through SimpleSetup::simplifySolution()'s simplifier (simplifyMax).
//
// Anytime planners are solved incrementally: solve() is called again for each budget in
// turn and continues from the tree it has (OMPL's planners keep their state between
// calls), so one run yields the path at every budget. At each budget the raw solution
// and a simplified copy are written; the copy's simplification time is reported apart
// (the planner's own tree is not touched by it). RRT-Connect stops at its first solution.
//
// usage: ompl_grid JOB.txt OUT.jsonl
// JOB.txt, one key per line:
//   bitmap PATH          raw file: "GRID <nx> <ny>\n" then nx*ny bytes, row 0 at the bottom, 1 = free
//   origin X Y           world position [m] of node (0, 0)
//   spacing S            node spacing [m]; a state reads its nearest node
//   motion_step M        motion-check step [m]
//   budgets B1 B2 ...    ascending wall-time budgets [s]
//   planners NAME ...    bitstar abitstar aitstar rrtstar informed_rrtstar rrtconnect
//   seeds S1 S2 ...
//   query ID SX SY GX GY (repeatable)
//   check X Y            (repeatable) write whether the point is free: a self-check
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/ABITstar.h>
#include <ompl/geometric/planners/informedtrees/AITstar.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

struct Query {
  std::string id;
  double sx, sy, gx, gy;
};

struct Job {
  std::string bitmap;
  double ox = 0, oy = 0, spacing = 0, motion_step = 0;
  std::vector<double> budgets;
  std::vector<std::string> planners;
  std::vector<unsigned> seeds;
  std::vector<Query> queries;
  std::vector<std::pair<double, double>> checks;  // points whose validity is printed (a self-check)
};

static Job read_job(const std::string &path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open job file " + path);
  Job job;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string key;
    if (!(ss >> key) || key[0] == '#') continue;
    if (key == "bitmap") ss >> job.bitmap;
    else if (key == "origin") ss >> job.ox >> job.oy;
    else if (key == "spacing") ss >> job.spacing;
    else if (key == "motion_step") ss >> job.motion_step;
    else if (key == "budgets") { double b; while (ss >> b) job.budgets.push_back(b); }
    else if (key == "planners") { std::string p; while (ss >> p) job.planners.push_back(p); }
    else if (key == "seeds") { unsigned s; while (ss >> s) job.seeds.push_back(s); }
    else if (key == "query") { Query q; ss >> q.id >> q.sx >> q.sy >> q.gx >> q.gy; job.queries.push_back(q); }
    else if (key == "check") { double x, y; ss >> x >> y; job.checks.push_back({x, y}); }
    else throw std::runtime_error(path + ": unknown key '" + key + "'");
    const bool listed = key == "budgets" || key == "planners" || key == "seeds";  // read until the line ends
    if (!listed && ss.fail()) throw std::runtime_error(path + ": cannot read the values of '" + line + "'");
  }
  if (job.bitmap.empty() || job.spacing <= 0 || job.motion_step <= 0 || job.budgets.empty() || job.planners.empty() || job.seeds.empty())
    throw std::runtime_error(path + ": needs bitmap, spacing, motion_step, budgets, planners and seeds");
  return job;
}

struct Bitmap {
  int nx = 0, ny = 0;
  std::vector<unsigned char> free;
};

static Bitmap read_bitmap(const std::string &path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open bitmap " + path);
  std::string magic;
  Bitmap b;
  in >> magic >> b.nx >> b.ny;
  if (magic != "GRID" || b.nx <= 0 || b.ny <= 0) throw std::runtime_error(path + ": not a GRID bitmap");
  in.get();  // the newline after the header
  b.free.resize(static_cast<size_t>(b.nx) * b.ny);
  in.read(reinterpret_cast<char *>(b.free.data()), static_cast<std::streamsize>(b.free.size()));
  if (!in) throw std::runtime_error(path + ": truncated bitmap");
  return b;
}

static ob::PlannerPtr make_planner(const std::string &name, const ob::SpaceInformationPtr &si) {
  if (name == "bitstar") return std::make_shared<og::BITstar>(si);
  if (name == "abitstar") return std::make_shared<og::ABITstar>(si);
  if (name == "aitstar") return std::make_shared<og::AITstar>(si);
  if (name == "rrtstar") return std::make_shared<og::RRTstar>(si);
  if (name == "informed_rrtstar") return std::make_shared<og::InformedRRTstar>(si);
  if (name == "rrtconnect") return std::make_shared<og::RRTConnect>(si);
  throw std::runtime_error("unknown planner '" + name + "'");
}

static void write_path(std::ostream &out, const og::PathGeometric &p) {
  out << "[";
  for (std::size_t i = 0; i < p.getStateCount(); ++i) {
    const auto *s = p.getState(i)->as<ob::RealVectorStateSpace::StateType>();
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s[%.6f,%.6f]", i ? "," : "", s->values[0], s->values[1]);
    out << buf;
  }
  out << "]";
}

int main(int argc, char **argv) {
  if (argc != 3) {
    std::cerr << "usage: ompl_grid JOB.txt OUT.jsonl\n";
    return 2;
  }
  try {
    const Job job = read_job(argv[1]);
    const Bitmap bm = read_bitmap(job.bitmap);
    std::ofstream out(argv[2]);
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
    const double inv = 1.0 / job.spacing;
    auto free_at = [&](double x, double y) {
      const long ix = std::lround((x - job.ox) * inv);
      const long iy = std::lround((y - job.oy) * inv);
      if (ix < 0 || iy < 0 || ix >= bm.nx || iy >= bm.ny) return false;
      return bm.free[static_cast<size_t>(iy) * bm.nx + ix] != 0;
    };
    for (const auto &c : job.checks)
      out << "{\"check\":[" << c.first << "," << c.second << "],\"free\":" << (free_at(c.first, c.second) ? "true" : "false") << "}\n";
    using clock = std::chrono::steady_clock;
    for (const Query &q : job.queries) {
      for (const std::string &name : job.planners) {
        for (unsigned seed : job.seeds) {
          ompl::RNG::setSeed(seed + 1);  // OMPL refuses seed 0
          auto space = std::make_shared<ob::RealVectorStateSpace>(2);
          ob::RealVectorBounds bounds(2);
          bounds.setLow(0, job.ox - 0.5 * job.spacing);
          bounds.setHigh(0, job.ox + (bm.nx - 0.5) * job.spacing);
          bounds.setLow(1, job.oy - 0.5 * job.spacing);
          bounds.setHigh(1, job.oy + (bm.ny - 0.5) * job.spacing);
          space->setBounds(bounds);
          og::SimpleSetup ss(space);
          ss.setStateValidityChecker([&](const ob::State *st) {
            const auto *s = st->as<ob::RealVectorStateSpace::StateType>();
            return free_at(s->values[0], s->values[1]);
          });
          auto si = ss.getSpaceInformation();
          si->setStateValidityCheckingResolution(job.motion_step / space->getMaximumExtent());
          ob::ScopedState<> start(space), goal(space);
          start[0] = q.sx; start[1] = q.sy;
          goal[0] = q.gx; goal[1] = q.gy;
          ss.setStartAndGoalStates(start, goal);
          ss.setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
          ss.setPlanner(make_planner(name, si));
          ss.setup();
          const bool anytime = name != "rrtconnect";
          std::vector<double> budgets = anytime ? job.budgets : std::vector<double>{job.budgets.back()};
          double used = 0.0;
          for (double b : budgets) {
            const auto t0 = clock::now();
            ss.solve(ob::timedPlannerTerminationCondition(std::max(b - used, 0.0)));
            used += std::chrono::duration<double>(clock::now() - t0).count();
            const bool exact = ss.haveExactSolutionPath();
            out << "{\"query\":\"" << q.id << "\",\"planner\":\"" << name << "\",\"seed\":" << seed
                << ",\"budget_s\":" << b << ",\"solve_s\":" << used << ",\"solved\":" << (exact ? "true" : "false");
            if (exact) {
              og::PathGeometric raw(ss.getSolutionPath());
              og::PathGeometric simp(raw);
              const auto t1 = clock::now();
              og::PathSimplifier(si).simplifyMax(simp);
              const double simplify_s = std::chrono::duration<double>(clock::now() - t1).count();
              out << ",\"simplify_s\":" << simplify_s << ",\"raw\":";
              write_path(out, raw);
              out << ",\"simplified\":";
              write_path(out, simp);
            }
            out << "}\n";
            out.flush();
            if (!anytime && exact) break;
          }
        }
      }
    }
  } catch (const std::exception &e) {
    std::cerr << "ompl_grid: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
