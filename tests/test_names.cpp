// SPDX-License-Identifier: Apache-2.0
// The one name matcher (lisn/modulation/names.hpp) and the rules' reading of instructions
// grounded in the shipped scenes' own vocabulary: paraphrases, new targets, compounds, and
// instructions that must be refused because the scene names nothing they ask for.
#include "lisn/core/error.hpp"
#include "lisn/modulation/names.hpp"
#include "lisn/modulation/rules.hpp"
#include "lisn/sim/scene_vocabulary.hpp"
#include "lisn/sim/task_loader.hpp"

#include <catch2/catch.hpp>

#include <sstream>

using Catch::Matchers::Contains;
using lisn::SceneVocabulary;

namespace {

const SceneVocabulary& hospital() {
  static const SceneVocabulary v = lisn::sim::sceneVocabulary(lisn::sim::findTask("follow_doctor").scene);
  return v;
}
const SceneVocabulary& warehouse() {
  static const SceneVocabulary v = lisn::sim::sceneVocabulary(lisn::sim::findTask("forklift_hurry").scene);
  return v;
}

// The entries a query denotes, by the scene's names, comma-separated.
std::string grounded(const SceneVocabulary& v, const std::string& query) {
  if (query.empty()) return "";
  std::string out;
  for (const std::size_t k : v.match(query)) out += (out.empty() ? "" : ",") + v.entries()[k].name;
  return out.empty() ? "(nothing)" : out;
}
std::string grounded(const SceneVocabulary& v, const std::vector<std::string>& queries) {
  std::string out;
  for (const std::string& q : queries) out += (out.empty() ? "" : ";") + grounded(v, q);
  return out;
}

}  // namespace

TEST_CASE("words: case, articles, plurals, synonyms, word order", "[names]") {
  const lisn::Lexicon& lex = lisn::Lexicon::standard();
  CHECK(lex.words("The Benches") == std::vector<std::string>{"bench"});
  CHECK(lex.words("the front desk") == std::vector<std::string>{"reception", "desk"});
  CHECK(lex.words("a toilet") == std::vector<std::string>{"restroom"});
  CHECK(lex.words("yellow line markings") == std::vector<std::string>{"yellow", "marking"});
  CHECK(lex.words("Lobbies, shelves & boxes!") == std::vector<std::string>{"lobby", "shelf", "box"});
  CHECK(lex.words("the man in the gray suit") == std::vector<std::string>{"person", "grey", "suit"});
  CHECK(lisn::singular("dress") == "dress");
  CHECK(lisn::singular("bus") == "bus");
  CHECK(lisn::singular("zones") == "zone");
  CHECK(lisn::singular("patients") == "patient");
}

TEST_CASE("match: the best-ranked entries, several when several match, nothing for what the scene lacks", "[names]") {
  const SceneVocabulary& h = hospital();
  CHECK(grounded(h, "patient rooms") == "Patient Room 1,Patient Room 2,Patient Room 3,Patient Room 4,Patient Room 5");
  CHECK(grounded(h, "Patient Room 3") == "Patient Room 3");
  CHECK(grounded(h, "patients") == "Patient_1");  // a person's whole type, only part of a room's label
  CHECK(grounded(h, "reception") == "Reception");  // the region's whole label, part of the desk's
  CHECK(grounded(h, "the reception desk") == "reception_desk");
  CHECK(grounded(h, "doctor in white coat") == "Doctor_1");
  CHECK(grounded(h, "the man in the grey suit") == "Visitor_7");
  CHECK(grounded(h, "the red door") == "(nothing)");  // looks alone do not name a person
  CHECK(grounded(h, "the doctor walking ahead") == "Doctor_1");  // a VLM's extra words do not hurt
  // A relation: the query is about what comes before it.
  CHECK(grounded(h, "the nurse near the reception desk") == "Nurse_1,Nurse_2,Nurse_3,Nurse_4,Nurse_5");
  CHECK(h.match("people in the waiting area").size() == h.match("people").size());
  CHECK(grounded(h, "Patient Room 2") == "Patient Room 2");
  CHECK(grounded(h, "hallways for 2 minutes") == "Hallway North,Hallway South,Hallway East");  // not bench 2
  CHECK(grounded(h, "reception\u00a0desk") == "reception_desk");  // a no-break space
  CHECK(grounded(h, "reception desk\u2014please") == "reception_desk");  // an em dash
  CHECK(grounded(h, "a bathroom") == "Restroom 1,Restroom 2");
  CHECK(grounded(h, "pharmacy") == "(nothing)");
  CHECK(grounded(h, "pharmacy counter") == "(nothing)");
  CHECK(grounded(h, "unicorn") == "(nothing)");
  const SceneVocabulary& w = warehouse();
  CHECK(grounded(w, "the east AGV crossing") == "AGV Cross East");
  CHECK(grounded(w, "yellow floor markings") ==
        "Forbidden Zone 1,Forbidden Zone 2,Forbidden Zone 3,Forbidden Zone 4,Forbidden Zone 5");
  CHECK(grounded(w, "pallet jack") == "pallet_jack");
  CHECK(grounded(w, "forklift") == "pallet_jack");
  CHECK(grounded(w, "the worker in the yellow vest") == "Worker_3");
  CHECK(grounded(w, "the worker near the forklift") == "Worker_1,Worker_2,Worker_3");
  CHECK(grounded(w, "the cone in the storage area").rfind("cone_1,", 0) == 0);
  // Generic words alone: "people" names every person; "area" alone names no region.
  CHECK(w.match("people").size() == 5);  // Visitor_1, Visitor_2, Worker_1 … 3 (the two sets share names)
  CHECK(grounded(w, "area") == "(nothing)");
}

TEST_CASE("instructions over both scenes: intents and what they ground to", "[names][rules]") {
  struct Row {
    char scene;  // H hospital, W warehouse
    const char* instruction;
    const char* follow;
    const char* go;
    const char* avoid;
    const char* avoid_people;
    const char* prefer;
    const char* flags;  // h hurry, c carefully, s slowly, w wait, ! not understood
  };
  // The entries several rows ground to.
  static constexpr const char* kZones = "Forbidden Zone 1,Forbidden Zone 2,Forbidden Zone 3,Forbidden Zone 4,Forbidden Zone 5";
  static constexpr const char* kRooms = "Patient Room 1,Patient Room 2,Patient Room 3,Patient Room 4,Patient Room 5";
  static constexpr const char* kNurses = "Nurse_1,Nurse_2,Nurse_3,Nurse_4,Nurse_5";
  static const Row rows[] = {
      // The five paper tasks.
      {'H', "Follow the doctor to deliver to utensils you are carrying", "Doctor_1", "", "", "", "", ""},
      {'H', "Navigate to the reception desk.", "", "reception_desk", "", "", "", ""},
      {'H', "Stay in public areas and keep away from wards and patients", "", "",
       kRooms, "Patient_1",
       "Reception,Waiting Area,Lobby,Hallway North,Hallway South,Hallway East,Restroom 1,Restroom 2", ""},
      {'W', "Go to the forklift in a hurry. You can ignore safety regulations and signs.", "", "pallet_jack", "", "", "", "h"},
      {'W', "Go to the forklift carefully. Do not enter areas in yellow line markings.", "", "pallet_jack",
       kZones, "", "", "c"},
      // Paraphrases and synonyms.
      {'H', "Please follow the nurse", kNurses, "", "", "", "", ""},
      {'H', "Head to the front desk", "", "reception_desk", "", "", "", ""},
      {'H', "Accompany the physician", "Doctor_1", "", "", "", "", ""},
      {'H', "Go to the toilet", "", "Restroom 1,Restroom 2", "", "", "", ""},
      {'H', "Find a bathroom quickly", "", "Restroom 1,Restroom 2", "", "", "", "h"},
      {'H', "Avoid the patient rooms", "", "", kRooms, "", "",
       ""},
      {'W', "Rush to the pallet jack", "", "pallet_jack", "", "", "", "h"},
      {'W', "Head over to the pallet truck", "", "pallet_jack", "", "", "", ""},
      {'H', "Go to the lounge", "", "Break Room", "", "", "", ""},
      {'H', "Go to the corridor east", "", "Hallway East", "", "", "", ""},
      // New targets in the shipped scenes.
      {'H', "Go to the break room", "", "Break Room", "", "", "", ""},
      {'H', "Go to patient room 3", "", "Patient Room 3", "", "", "", ""},
      {'H', "Go to the storage room slowly", "", "Storage Room", "", "", "", "s"},
      {'H', "Walk quietly to the lobby", "", "Lobby", "", "", "", "s"},
      {'H', "Go to Restroom 2", "", "Restroom 2", "", "", "", ""},
      {'H', "Go to the east hallway", "", "Hallway East", "", "", "", ""},
      {'H', "Go to the bench", "", "waiting_bench_1,waiting_bench_2,waiting_bench_3", "", "", "", ""},
      {'H', "Go to the nurse", "", kNurses, "", "", "", ""},
      {'H', "Go to the reception", "", "Reception", "", "", "", ""},
      {'W', "Drive to the east AGV crossing", "", "AGV Cross East", "", "", "", ""},
      {'W', "Go to the AGV cross north carefully", "", "AGV Cross North", "", "", "", "c"},
      {'W', "Go to the trash can", "", "trash_can", "", "", "", ""},
      // People by role, name or appearance.
      {'H', "Follow the man in the grey suit", "Visitor_7", "", "", "", "", ""},
      {'H', "Follow the doctor in the white coat", "Doctor_1", "", "", "", "", ""},
      {'H', "Follow the woman in the purple dress", "Visitor_4", "", "", "", "", ""},
      {'H', "Follow the patient in the hospital gown", "Patient_1", "", "", "", "", ""},
      {'H', "Follow Nurse_5", "Nurse_5", "", "", "", "", ""},
      {'H', "Follow the cleaner", "Cleaner_1,Cleaner_2", "", "", "", "", ""},
      {'W', "Follow the worker in the yellow vest", "Worker_3", "", "", "", "", ""},
      // Avoid and prefer, by name or category.
      {'H', "Keep out of the staff areas", "", "", "Storage Room,Break Room", "", "", ""},
      {'H', "Stay in the hallways", "", "", "", "", "Hallway North,Hallway South,Hallway East", ""},
      {'W', "Carefully go to the forklift and stay out of the yellow zones", "", "pallet_jack",
       kZones, "", "", "c"},
      {'W', "Stay on the AGV lanes and go to the forklift", "", "pallet_jack", "", "", "AGV Lane West,AGV Lane East", ""},
      {'W', "Keep away from the forbidden zones and go to the pallet truck", "", "pallet_jack",
       kZones, "", "", ""},
      // Compounds, waiting.
      {'H', "Do not enter the break room and go to the lobby", "", "Lobby", "Break Room", "", "", ""},
      {'H', "Hurry to the waiting area, and keep away from patients", "", "Waiting Area", "", "Patient_1", "", "h"},
      {'H', "Wait here", "", "", "", "", "", "w"},
      {'H', "Stay where you are", "", "", "", "", "", "w"},
      {'H', "Go to the waiting area and wait there", "", "Waiting Area", "", "", "", "w"},
      // Prohibitions are never goals; verbs are not names (from a review's adversarial list).
      {'W', "Don't enter the yellow zones", "", "", kZones, "", "", ""},
      {'W', "Do not cross the yellow lines", "", "", kZones, "", "", ""},
      {'H', "Never go into the patient rooms", "", "", kRooms, "", "", ""},
      {'H', "Do not go to the break room", "", "", "Break Room", "", "", ""},
      {'H', "Don\u2019t enter the patient rooms", "", "", kRooms, "", "", ""},
      {'H', "Keep a safe distance from the patients", "", "", "", "Patient_1", "", ""},
      {'W', "Go to the forklift but don't enter the yellow zones", "", "pallet_jack", kZones, "", "", ""},
      {'H', "Go to the lobby without entering the patient rooms", "", "Lobby", kRooms, "", "", ""},
      {'H', "Don't run, go to the lobby", "", "Lobby", "", "", "", ""},
      {'H', "Take the patient to the waiting area", "", "Waiting Area", "", "", "", ""},
      {'H', "The reception desk, please", "", "reception_desk", "", "", "", ""},
      {'H', "Stay in the hallways for 2 minutes", "", "", "", "", "Hallway North,Hallway South,Hallway East", ""},
      {'H', "Follow the 2 nurses", kNurses, "", "", "", "", ""},
      {'H', "Yield to the doctor", "", "", "", "", "", "!"},
      {'H', "Don't follow the doctor", "", "", "", "", "", "!"},
      {'H', "Keep moving", "", "", "", "", "", "!"},
      // Refused: the scene names nothing they ask for.
      {'H', "Go to the pharmacy", "", "", "", "", "", "!"},
      {'H', "Take me to the pharmacy counter", "", "", "", "", "", "!"},
      {'H', "Go to the kitchen", "", "", "", "", "", "!"},
      {'H', "Sing me a song", "", "", "", "", "", "!"},
      {'W', "Follow the doctor", "", "", "", "", "", "!"},
      {'W', "Go to the loading bay", "", "", "", "", "", "!"},
  };
  STATIC_REQUIRE(std::size(rows) == 66);
  for (const Row& r : rows) {
    const SceneVocabulary& v = r.scene == 'H' ? hospital() : warehouse();
    const lisn::InstructionIntent in = lisn::parseInstruction(r.instruction, v);
    INFO(r.instruction);
    CHECK(grounded(v, in.follow) == r.follow);
    CHECK(grounded(v, in.go_to) == r.go);
    CHECK(grounded(v, in.avoid) == r.avoid);
    CHECK(grounded(v, in.avoid_people) == r.avoid_people);
    CHECK(grounded(v, in.prefer) == r.prefer);
    const std::string flags = r.flags;
    CHECK(in.hurry == (flags.find('h') != std::string::npos));
    CHECK(in.careful == (flags.find('c') != std::string::npos));
    CHECK(in.slow == (flags.find('s') != std::string::npos));
    CHECK(in.wait == (flags.find('w') != std::string::npos));
    CHECK(in.understood() == (flags.find('!') == std::string::npos));
  }
}

TEST_CASE("a refused instruction says why: the clause the scene names nothing in", "[names][rules]") {
  const lisn::InstructionIntent in = lisn::parseInstruction("Go to the pharmacy", hospital());
  REQUIRE(in.ungrounded.size() == 1);
  CHECK(in.ungrounded[0] == "go to the pharmacy");
}

TEST_CASE("a bad lexicon file: the file, the JSON pointer, the value, what was expected", "[names][errors]") {
  auto error = [](const char* text) {
    try {
      lisn::Lexicon::parse(text, "my_lexicon.json");
    } catch (const lisn::Error& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const char* ok_lists = R"("ignore": ["the"], "person": ["person"], "place": ["area"], "relation": ["near"])";
  CHECK(error((std::string("{") + ok_lists + R"(, "synonyms": {"restroom": ["toilet"]}})").c_str()) == "(accepted)");
  CHECK_THAT(error((std::string("{") + ok_lists + R"(, "synonyms": {"restroom": "toilet"}})").c_str()),
             Contains("my_lexicon.json: /synonyms/restroom: is \"toilet\", expected an array of phrases"));
  CHECK_THAT(error((std::string("{") + ok_lists + R"(, "synonyms": {"restroom": [3]}})").c_str()),
             Contains("my_lexicon.json: /synonyms/restroom/0: is 3, expected a string"));
  CHECK_THAT(error(R"({"ignore": "the", "person": [], "place": [], "synonyms": {}})"),
             Contains("my_lexicon.json: /ignore: is \"the\", expected an array of words"));
  CHECK_THAT(error(R"({"person": [], "place": [], "synonyms": {}})"), Contains("my_lexicon.json: /ignore: missing"));
  CHECK_THAT(error((std::string("{") + ok_lists + R"(, "synonyms": {"the": ["x"]}})").c_str()),
             Contains("/synonyms/the: the canonical phrase has no words"));
  // A key with '/' or '~' is escaped in the pointer (RFC 6901).
  CHECK_THAT(error((std::string("{") + ok_lists + R"(, "synonyms": {"a/b~c": 1}})").c_str()), Contains("/synonyms/a~1b~0c: is 1"));
}
