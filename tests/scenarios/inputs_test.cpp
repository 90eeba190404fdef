// Start positions from a file (--initial file:PATH): taken as given, and bad files named by row and rule.
#include <swarm/scenario/simulation.hpp>
#include <swarm/scenario/suite.hpp>
#include <swarm/engine/world_description.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace swarm::scenario {
namespace {

std::string writeCsv(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / ("swarm_inputs_test_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream(path) << text;
  return path.string();
}

ScenarioConfig startFrom(const std::string& path, const std::string& plant, int robots) {
  ScenarioConfig c;
  c.scenario = "transport";
  c.robots = robots;
  c.plant = plant;
  c.quiet = true;
  c.initial = "file:" + path;
  return c;
}

std::string errorOf(const ScenarioConfig& c) {
  try {
    Simulation simulation(c);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(InitialPositionsFile, AreTheStartOfBothPlants) {
  const std::string path = writeCsv("three.csv", "# x, y in m\n0.1,0.2\n0.5,0.5\n0.9,0.75\n");
  for (const char* plant : {"box2d", "ideal"}) {
    Simulation simulation(startFrom(path, plant, 3));
    const PointArray& x = simulation.state().positions_m;
    EXPECT_NEAR(x(0, 0), 0.1, 1e-12) << plant;
    EXPECT_NEAR(x(0, 1), 0.2, 1e-12);
    EXPECT_NEAR(x(2, 0), 0.9, 1e-12);
    EXPECT_NEAR(x(2, 1), 0.75, 1e-12);
  }
  std::filesystem::remove(path);
}

TEST(InitialPositionsFile, BadFilesAreNamedByRowAndRule) {
  struct Case {
    const char* name;
    const char* text;
    const char* plant;
    int robots;
    const char* fragment;
  };
  const Case cases[] = {
      {"shape.csv", "0.1,0.2,0.3\n0.4,0.5,0.6\n", "box2d", 2, "positions are N x 2"},
      {"count.csv", "0.1,0.2\n0.4,0.5\n", "box2d", 3, "holds 2 robots, robots = 3; set --robots 2"},
      {"nan.csv", "0.1,0.2\nnan,0.5\n", "box2d", 2, "row 1, column 0 is not finite"},
      {"outside.csv", "0.1,0.2\n1.2,0.5\n", "ideal", 2, "row 1 (1.2, 0.5) m is outside the arena"},
      {"wall.csv", "0.002,0.2\n0.4,0.5\n", "box2d", 2, "robot 0 at (0.002, 0.2) m (radius 0.005 m): the disc must lie inside"},
      {"overlap.csv", "0.3,0.3\n0.309,0.3\n", "box2d", 2, "robot 1 at (0.309, 0.3) m (radius 0.005 m) overlaps robot 0"},
      {"word.csv", "0.1,0.2\n0.4,x\n", "box2d", 2, "'x' is not a number"},
  };
  for (const Case& k : cases) {
    const std::string path = writeCsv(k.name, k.text);
    const std::string message = errorOf(startFrom(path, k.plant, k.robots));
    EXPECT_NE(message.find(k.fragment), std::string::npos) << k.name << ": '" << message << "'";
    EXPECT_NE(message.find(path), std::string::npos) << k.name << ": the file is named";
    std::filesystem::remove(path);
  }
  // Discs exactly touching are accepted; the overlapping pair is fine as points (ideal plant).
  const std::string touching = writeCsv("touching.csv", "0.3,0.3\n0.31,0.3\n");
  EXPECT_EQ(errorOf(startFrom(touching, "box2d", 2)), "");
  std::filesystem::remove(touching);
  const std::string close = writeCsv("close.csv", "0.3,0.3\n0.309,0.3\n");
  EXPECT_EQ(errorOf(startFrom(close, "ideal", 2)), "");
  std::filesystem::remove(close);
  const std::string missing = (std::filesystem::temp_directory_path() / "swarm_no_such_start.csv").string();
  EXPECT_NE(errorOf(startFrom(missing, "box2d", 2)).find("not found"), std::string::npos);
}

}  // namespace
}  // namespace swarm::scenario

namespace swarm::scenario {
namespace {

std::string writeToml(const std::string& name, const std::string& text) { return writeCsv(name, text); }

std::string obstacleError(const std::string& text) {
  const std::string path = writeToml("obstacles.toml", text);
  try {
    readObstacleFile(path, engine::Arena{1.0, 1.0});
  } catch (const InputError& e) {
    std::filesystem::remove(path);
    return e.what();
  }
  std::filesystem::remove(path);
  return "";
}

TEST(ObstacleFile, ReadsCirclesBoxesAndPolygons) {
  const std::string path = writeToml("good.toml", R"(
[[circle]]
center = [0.3, 0.4]
radius = 0.1
[[box]]
center = [0.7, 0.3]
half_extents = [0.1, 0.05]
angle = 0.5
[[box]]
center = [0.7, 0.8]
half_extents = [0.05, 0.05]
[[polygon]]
vertices = [[0.1, 0.8], [0.3, 0.8], [0.2, 0.95]]
)");
  const std::vector<engine::Obstacle> obstacles = readObstacleFile(path, engine::Arena{1.0, 1.0});
  ASSERT_EQ(obstacles.size(), 4u);  // grouped by kind (box, circle, polygon), each kind in file order
  EXPECT_EQ(std::get<engine::BoxObstacle>(obstacles[0]).angle_rad, 0.5);
  EXPECT_EQ(std::get<engine::BoxObstacle>(obstacles[1]).angle_rad, 0.0);
  const auto& circle = std::get<engine::CircleObstacle>(obstacles[2]);
  EXPECT_EQ(circle.radius_m, 0.1);
  EXPECT_EQ(circle.center_m, Vec2(0.3, 0.4));
  EXPECT_EQ(std::get<engine::PolygonObstacle>(obstacles[3]).vertices_m.size(), 3u);
  // Through the config: added to the layout's, masked in the target, robots placed outside them.
  ScenarioConfig c;
  c.scenario = "transport";
  c.robots = 200;
  c.quiet = true;
  c.obstacle_file = path;
  Simulation simulation(c, makeLayoutObstacles(c));
  EXPECT_EQ(simulation.model().world.obstacles.size(), 4u);
  for (Eigen::Index i = 0; i < simulation.state().positions_m.rows(); ++i)
    EXPECT_FALSE(engine::isInsideAnyObstacle(simulation.model().world, simulation.state().positions_m.row(i).transpose()));
  std::filesystem::remove(path);
}

TEST(ObstacleFile, MalformedFilesAreNamedByElementKeyAndRule) {
  EXPECT_NE(obstacleError("[[circle]]\ncenter = [0.3, 0.4\n").find("line "), std::string::npos);
  EXPECT_NE(obstacleError("[[circle]]\ncenter = [0.3, 0.4]\n").find("circle[0].radius must be a finite number"),
            std::string::npos);
  EXPECT_NE(obstacleError("[[circle]]\ncenter = [0.3]\nradius = 0.1\n").find("circle[0].center must be [x, y]"),
            std::string::npos);
  EXPECT_NE(obstacleError("[[circle]]\ncenter = [0.3, 0.4]\nradius = 0.1\nradus = 2\n").find("unknown key 'radus'"),
            std::string::npos);
  EXPECT_NE(obstacleError("[[star]]\ncenter = [0.3, 0.4]\n").find("unknown obstacle kind 'star'"), std::string::npos);
  EXPECT_NE(obstacleError("").find("no obstacles"), std::string::npos);
  const std::string outside = obstacleError("[[box]]\ncenter = [0.5, 0.5]\nhalf_extents = [0.1, 0.1]\n"
                                            "[[box]]\ncenter = [0.95, 0.5]\nhalf_extents = [0.1, 0.1]\n");
  EXPECT_NE(outside.find("box[1]"), std::string::npos) << outside;
  const std::string concave = obstacleError("[[polygon]]\nvertices = [[0.1, 0.1], [0.5, 0.1], [0.3, 0.2], [0.5, 0.5], [0.1, 0.5]]\n");
  EXPECT_NE(concave.find("polygon[0]"), std::string::npos) << concave;
  EXPECT_NE(concave.find("obstacle file '"), std::string::npos) << concave;
}

}  // namespace
}  // namespace swarm::scenario
