// The compiled models against the published Gym v2-v4 facts (gym-mujoco-facts.md section 1).
#include "learning/sim/model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "core/base/check.h"
#include "learning/sim/locomotion.h"

namespace evb::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

int Id(const mjModel& m, mjtObj type, const char* name) {
  const int id = mj_name2id(&m, type, name);
  EXPECT_GE(id, 0) << name;
  return id;
}

double TotalMass(const mjModel& m) {
  double total = 0;
  for (int b = 0; b < m.nbody; ++b) total += m.body_mass[b];
  return total;
}

struct JointFact {
  const char* name;
  double low, high;  // radians
};

void ExpectJoints(const mjModel& m, const std::vector<JointFact>& facts) {
  for (const char* root : {"rootx", "rootz", "rooty"}) {
    const int j = Id(m, mjOBJ_JOINT, root);
    EXPECT_FALSE(m.jnt_limited[j]) << root;
    EXPECT_EQ(m.dof_armature[m.jnt_dofadr[j]], 0.0) << root;
    EXPECT_EQ(m.dof_damping[m.jnt_dofadr[j]], 0.0) << root;
    EXPECT_EQ(m.jnt_stiffness[j], 0.0) << root;
  }
  EXPECT_EQ(m.jnt_type[0], mjJNT_SLIDE);
  EXPECT_EQ(m.jnt_type[1], mjJNT_SLIDE);
  EXPECT_EQ(m.jnt_type[2], mjJNT_HINGE);
  for (const auto& f : facts) {
    const int j = Id(m, mjOBJ_JOINT, f.name);
    EXPECT_TRUE(m.jnt_limited[j]) << f.name;
    EXPECT_NEAR(m.jnt_range[2 * j], f.low, 1e-12) << f.name;
    EXPECT_NEAR(m.jnt_range[2 * j + 1], f.high, 1e-12) << f.name;
  }
}

void ExpectMotors(const mjModel& m, const std::vector<std::pair<const char*, double>>& joint_gear) {
  ASSERT_EQ(m.nu, static_cast<int>(joint_gear.size()));
  for (int i = 0; i < m.nu; ++i) {
    EXPECT_EQ(m.actuator_trnid[2 * i], Id(m, mjOBJ_JOINT, joint_gear[i].first)) << "actuator " << i;
    EXPECT_EQ(m.actuator_gear[6 * i], joint_gear[i].second) << "actuator " << i;
    EXPECT_TRUE(m.actuator_ctrllimited[i]);
    EXPECT_EQ(m.actuator_ctrlrange[2 * i], -1.0);
    EXPECT_EQ(m.actuator_ctrlrange[2 * i + 1], 1.0);
  }
}

void ExpectDefaultSolver(const mjModel& m) {
  EXPECT_EQ(m.opt.solver, mjSOL_NEWTON);
  EXPECT_EQ(m.opt.iterations, 100);
  EXPECT_EQ(m.opt.tolerance, 1e-8);
  EXPECT_EQ(m.opt.cone, mjCONE_PYRAMIDAL);
  EXPECT_EQ(m.opt.gravity[2], -9.81);
}

TEST(SimModel, HopperFacts) {
  Hopper env;
  const mjModel& m = env.model();
  EXPECT_EQ(m.nq, 6);
  EXPECT_EQ(m.nv, 6);
  EXPECT_EQ(m.nu, 3);
  EXPECT_EQ(m.opt.timestep, 0.002);
  EXPECT_EQ(m.opt.integrator, mjINT_RK4);
  EXPECT_EQ(env.frame_skip(), 4);
  EXPECT_DOUBLE_EQ(env.dt(), 0.008);
  ExpectDefaultSolver(m);
  EXPECT_NEAR(TotalMass(m), 15.820013, 1e-6);
  EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, "torso")], 3.665191, 1e-6);
  EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, "thigh")], 4.057891, 1e-6);
  EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, "leg")], 2.781357, 1e-6);
  EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, "foot")], 5.315575, 1e-6);
  ExpectJoints(m, {{"thigh_joint", -150 * kDeg, 0},
                   {"leg_joint", -150 * kDeg, 0},
                   {"foot_joint", -45 * kDeg, 45 * kDeg}});
  for (const char* j : {"thigh_joint", "leg_joint", "foot_joint"}) {
    const int dof = m.jnt_dofadr[Id(m, mjOBJ_JOINT, j)];
    EXPECT_EQ(m.dof_armature[dof], 1.0);
    EXPECT_EQ(m.dof_damping[dof], 1.0);
  }
  ExpectMotors(m, {{"thigh_joint", 200}, {"leg_joint", 200}, {"foot_joint", 200}});
  // qpos0: rootz has ref 1.25
  EXPECT_EQ(m.qpos0[0], 0.0);
  EXPECT_EQ(m.qpos0[1], 1.25);
  for (int i = 2; i < m.nq; ++i) EXPECT_EQ(m.qpos0[i], 0.0);
  // contact settings: bodies condim 1, floor condim 3, margin 0.001, solimp (.8 .8 .01), solref (.02 1)
  for (int g = 0; g < m.ngeom; ++g) {
    EXPECT_EQ(m.geom_condim[g], g == 0 ? 3 : 1) << g;
    EXPECT_EQ(m.geom_contype[g], 1);
    EXPECT_EQ(m.geom_conaffinity[g], 1);
    EXPECT_EQ(m.geom_margin[g], 0.001);
    EXPECT_EQ(m.geom_solimp[5 * g], 0.8);
    EXPECT_EQ(m.geom_solimp[5 * g + 1], 0.8);
    EXPECT_EQ(m.geom_solimp[5 * g + 2], 0.01);
    EXPECT_EQ(m.geom_solref[2 * g], 0.02);
    EXPECT_EQ(m.geom_solref[2 * g + 1], 1.0);
  }
  EXPECT_EQ(m.geom_friction[3 * Id(m, mjOBJ_GEOM, "floor")], 1.0);
  EXPECT_EQ(m.geom_friction[3 * Id(m, mjOBJ_GEOM, "torso_geom")], 0.9);
  EXPECT_EQ(m.geom_friction[3 * Id(m, mjOBJ_GEOM, "foot_geom")], 2.0);
}

TEST(SimModel, Walker2dFacts) {
  Walker2d env;
  const mjModel& m = env.model();
  EXPECT_EQ(m.nq, 9);
  EXPECT_EQ(m.nv, 9);
  EXPECT_EQ(m.nu, 6);
  EXPECT_EQ(m.opt.timestep, 0.002);
  EXPECT_EQ(m.opt.integrator, mjINT_RK4);
  EXPECT_EQ(env.frame_skip(), 4);
  EXPECT_DOUBLE_EQ(env.dt(), 0.008);
  ExpectDefaultSolver(m);
  EXPECT_NEAR(TotalMass(m), 23.677137, 1e-6);
  for (const char* b : {"foot", "foot_left"}) EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, b)], 3.166725, 1e-6);
  for (const char* b : {"thigh", "thigh_left"})
    EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, b)], 4.057891, 1e-6);
  for (const char* b : {"leg", "leg_left"}) EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, b)], 2.781357, 1e-6);
  EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, "torso")], 3.665191, 1e-6);
  ExpectJoints(m, {{"thigh_joint", -150 * kDeg, 0},
                   {"leg_joint", -150 * kDeg, 0},
                   {"foot_joint", -45 * kDeg, 45 * kDeg},
                   {"thigh_left_joint", -150 * kDeg, 0},
                   {"leg_left_joint", -150 * kDeg, 0},
                   {"foot_left_joint", -45 * kDeg, 45 * kDeg}});
  for (int dof = 3; dof < m.nv; ++dof) {
    EXPECT_EQ(m.dof_armature[dof], 0.01);
    EXPECT_EQ(m.dof_damping[dof], 0.1);
  }
  ExpectMotors(m, {{"thigh_joint", 100},
                   {"leg_joint", 100},
                   {"foot_joint", 100},
                   {"thigh_left_joint", 100},
                   {"leg_left_joint", 100},
                   {"foot_left_joint", 100}});
  EXPECT_EQ(m.qpos0[1], 1.25);
  for (int g = 0; g < m.ngeom; ++g) {
    EXPECT_EQ(m.geom_condim[g], 3);
    EXPECT_EQ(m.geom_conaffinity[g], g == 0 ? 1 : 0);
    EXPECT_EQ(m.geom_margin[g], 0.0);
    EXPECT_EQ(m.geom_solimp[5 * g], 0.9);  // MuJoCo defaults
    EXPECT_EQ(m.geom_solref[2 * g], 0.02);
  }
  EXPECT_EQ(m.geom_friction[3 * Id(m, mjOBJ_GEOM, "floor")], 0.7);
  EXPECT_EQ(m.geom_friction[3 * Id(m, mjOBJ_GEOM, "foot_geom")], 0.9);
  EXPECT_EQ(m.geom_friction[3 * Id(m, mjOBJ_GEOM, "foot_left_geom")], 1.9);  // v2-v4 (v5: 1.9 both)
}

TEST(SimModel, HalfCheetahFacts) {
  HalfCheetah env;
  const mjModel& m = env.model();
  EXPECT_EQ(m.nq, 9);
  EXPECT_EQ(m.nv, 9);
  EXPECT_EQ(m.nu, 6);
  EXPECT_EQ(m.opt.timestep, 0.01);
  EXPECT_EQ(m.opt.integrator, mjINT_EULER);
  EXPECT_EQ(env.frame_skip(), 5);
  EXPECT_DOUBLE_EQ(env.dt(), 0.05);
  ExpectDefaultSolver(m);
  EXPECT_NEAR(TotalMass(m), 14.0, 1e-9);  // settotalmass
  const std::vector<std::pair<const char*, double>> masses = {
      {"torso", 6.250209},  {"bthigh", 1.543515}, {"bshin", 1.587448}, {"bfoot", 1.095397},
      {"fthigh", 1.438075}, {"fshin", 1.200837},  {"ffoot", 0.884519}};
  for (const auto& [b, mass] : masses) EXPECT_NEAR(m.body_mass[Id(m, mjOBJ_BODY, b)], mass, 1e-6) << b;
  ExpectJoints(m, {{"bthigh", -.52, 1.05},
                   {"bshin", -.785, .785},
                   {"bfoot", -.4, .785},
                   {"fthigh", -1, .7},
                   {"fshin", -1.2, .87},
                   {"ffoot", -.5, .5}});
  const std::vector<std::tuple<const char*, double, double>> stiffness_damping = {
      {"bthigh", 240, 6},   {"bshin", 180, 4.5}, {"bfoot", 120, 3},
      {"fthigh", 180, 4.5}, {"fshin", 120, 3},   {"ffoot", 60, 1.5}};
  for (const auto& [j, k, c] : stiffness_damping) {
    const int id = Id(m, mjOBJ_JOINT, j);
    EXPECT_EQ(m.jnt_stiffness[id], k) << j;
    EXPECT_EQ(m.dof_damping[m.jnt_dofadr[id]], c) << j;
    EXPECT_EQ(m.dof_armature[m.jnt_dofadr[id]], 0.1) << j;
    EXPECT_EQ(m.jnt_solimp[5 * id], 0.0) << j;
    EXPECT_EQ(m.jnt_solimp[5 * id + 1], 0.8) << j;
    EXPECT_EQ(m.jnt_solimp[5 * id + 2], 0.03) << j;
  }
  ExpectMotors(
      m, {{"bthigh", 120}, {"bshin", 90}, {"bfoot", 60}, {"fthigh", 120}, {"fshin", 60}, {"ffoot", 30}});
  for (int i = 0; i < m.nq; ++i) EXPECT_EQ(m.qpos0[i], 0.0);
  for (int g = 0; g < m.ngeom; ++g) {
    EXPECT_EQ(m.geom_friction[3 * g], 0.4);
    EXPECT_EQ(m.geom_condim[g], 3);
    EXPECT_EQ(m.geom_solimp[5 * g], 0.0);
    EXPECT_EQ(m.geom_conaffinity[g], g == 0 ? 1 : 0);
    EXPECT_EQ(m.geom_size[3 * g], g == 0 ? 40.0 : 0.046);
  }
}

TEST(SimModel, SharedModelIsCompiledOnceAndShared) {
  Hopper a, b;
  EXPECT_EQ(&a.model(), &b.model());
  EXPECT_EQ(SharedModel("Hopper").get(), &a.model());
  EXPECT_NE(SharedModel("Walker2d").get(), &a.model());
}

TEST(SimModel, EmbeddedTextIsTheSourceFile) {
  for (const auto& name : EnvironmentNames()) {
    std::ifstream in(std::string(EVB_SIM_MODEL_DIR) + "/" + ModelFileName(name));
    ASSERT_TRUE(in) << name;
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(ModelXml(name), text.str()) << name;
  }
}

TEST(SimModel, UnknownNamesAndBadXmlFailClearly) {
  try {
    MakeEnvironment("Ant");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'Ant'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Hopper, Walker2d, HalfCheetah"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SharedModel("hopper"), InputError);
  try {
    CompileModelXml("<mujoco><worldbody><geom type=\"sphere\" size=\"0.1/2\"/></worldbody></mujoco>",
                    "bad.xml");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.xml"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadModelFile("/nonexistent/model.xml"), std::runtime_error);
  // a model of the wrong shape for the environment
  EXPECT_THROW(Hopper(SharedModel("Walker2d")), InputError);
  EXPECT_THROW(MakeMujocoEnvironment("HalfCheetah", SharedModel("Hopper")), InputError);
  EXPECT_NO_THROW(
      MakeMujocoEnvironment("Walker2d", LoadModelFile(std::string(EVB_SIM_MODEL_DIR) + "/walker2d.xml")));
}

TEST(SimModel, MujocoErrorsThrowInsteadOfExiting) {
  const ModelPtr m = SharedModel("Hopper");  // installs the handlers
  mjData* d = mj_makeData(m.get());
  try {
    mj_stackAlloc(d, 1 << 30);  // more than the arena: MuJoCo calls mju_error inside its C code
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("MuJoCo error"), std::string::npos) << e.what();
  }
  mj_deleteData(d);
}

TEST(SimModel, FactoryMakesEachEnvironment) {
  for (const auto& name : EnvironmentNames()) {
    auto env = MakeEnvironment(name);
    EXPECT_EQ(env->name(), name);
    EXPECT_EQ(env->max_episode_steps(), 1000);
    EXPECT_EQ(env->obs_dim(), name == "Hopper" ? 11 : 17);
    EXPECT_EQ(env->act_dim(), name == "Hopper" ? 3 : 6);
    EXPECT_TRUE((env->action_low().array() == -1.0).all());
    EXPECT_TRUE((env->action_high().array() == 1.0).all());
  }
}

}  // namespace
}  // namespace evb::sim
