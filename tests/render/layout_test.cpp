#include "swarm/render/layout.hpp"

#include <gtest/gtest.h>

#include "swarm/common/types.hpp"

namespace swarm::render {
namespace {

TEST(ParseLayout, OneRow) {
  const Layout l = parseLayout("swarm,density,target,field");
  EXPECT_EQ(l.panels, (std::vector<Panel>{Panel::Swarm, Panel::Density, Panel::Target, Panel::Field}));
  EXPECT_EQ(l.columns, 4);
}

TEST(ParseLayout, RowsAndAliases) {
  const Layout l = parseLayout(" Swarm , estimate / p_star,velocity");
  EXPECT_EQ(l.panels, (std::vector<Panel>{Panel::Swarm, Panel::Density, Panel::Target, Panel::Field}));
  EXPECT_EQ(l.columns, 2);
}

TEST(ParseLayout, UnknownPanelIsNamedWithTheValidOnes) {
  try {
    parseLayout("swarm,densty");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("'densty'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("swarm, density"), std::string::npos) << msg;
    EXPECT_NE(msg.find("field"), std::string::npos) << msg;
  }
}

TEST(ParseLayout, RejectsEmptyAndUnevenSpecs) {
  EXPECT_THROW(parseLayout(""), InputError);
  EXPECT_THROW(parseLayout("swarm,,field"), InputError);
  EXPECT_THROW(parseLayout("swarm,density/field"), InputError);
}

}  // namespace
}  // namespace swarm::render
