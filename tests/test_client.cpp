// Feedback clients (engine/client/): a C++ reader and a Python reader see the
// recorder's frames, in order, with the right labels; readers cannot write
// the pipeline's memory, and a crashed reader leaves the pipeline whole; the
// reader says when no pipeline runs and reattaches when one starts again.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>

#include "rtmsk/reader.hpp"
#include "rtmsk/client.h"
#include "parsers/osim/osim_loader.hpp"
#include "io/table_io.hpp"
#include "trial/gait_events.hpp"
#include "pipeline_support.hpp"
#include "io/trc_io.hpp"
#include "test_support.hpp"

using namespace rtmsk;
using namespace rtmsk::test;
using rtmsk::client::Reader;

namespace {

struct SeenFrame {
    std::uint64_t sequence;
    double time;
    std::vector<double> q;
};

// Waits until the pipeline's segments exist (the supervisor creates them first).
Reader attachSoon(const std::string& instance) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    for (;;) {
        try {
            return Reader(instance);
        } catch (const client::NotRunning&) {
            if (std::chrono::steady_clock::now() > deadline) throw;
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
    }
}

std::vector<SeenFrame> readAll(Reader& reader) {
    std::vector<SeenFrame> seen;
    for (;;) {
        const client::Frame* f = reader.waitNext(std::chrono::seconds(5));
        if (!f || (f->flags & pipeline::kEndOfStream)) break;
        const double* q = reader.getLayout().get(*f, client::Field::Q);
        seen.push_back({f->sequence, f->time, std::vector<double>(q, q + reader.getLabels().coordinates.size())});
    }
    return seen;
}

pid_t startPython(const std::string& instance, const std::string& out, double hold = 0, const char* field = "q") {
    const pid_t pid = fork();
    if (pid == 0) {
        setenv("PYTHONPATH", PYTHON_MODULE_DIR, 1);
        const std::string holdText = std::to_string(hold);
        execl(PYTHON_EXE, "python3", TEST_SOURCE_DIR "/client/python_reader.py", instance.c_str(), out.c_str(), holdText.c_str(), field,
              static_cast<char*>(nullptr));
        _exit(127);
    }
    return pid;
}

std::vector<SeenFrame> parsePython(const std::string& path, std::vector<std::string>& labels, std::uint64_t& missed) {
    std::ifstream in(path);
    std::vector<SeenFrame> seen;
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream ss(line);
        std::string head;
        ss >> head;
        if (head == "labels") {
            for (std::string l; ss >> l;) labels.push_back(l);
        } else if (head == "missed") {
            ss >> missed;
        } else {
            SeenFrame f{std::stoull(head), 0, {}};
            ss >> f.time;
            for (std::string v; ss >> v;) f.q.push_back(std::strtod(v.c_str(), nullptr));  // "nan" too, which >> refuses
            seen.push_back(f);
        }
    }
    return seen;
}

// Every frame a reader saw equals the recorder's row at that time, the
// sequence has no gap, and the run reaches the last recorded frame.
void expectSameAsRecorder(const std::vector<SeenFrame>& seen, const Table& recorded, const std::vector<std::string>& units,
                          const char* who) {
    ASSERT_GE(seen.size(), 100u) << who << " saw too few frames to compare";
    for (std::size_t i = 0; i < seen.size(); ++i) {
        if (i > 0) {
            ASSERT_EQ(seen[i].sequence, seen[i - 1].sequence + 1) << who << ": out of order or a frame missing";
        }
        const int row = nearestRow(recorded.time, seen[i].time, 1e-9);
        ASSERT_GE(row, 0) << who << ": frame at t=" << seen[i].time << " is not in the recording";
        ASSERT_EQ(seen[i].q.size(), units.size());
        for (std::size_t c = 0; c < units.size(); ++c) {
            const double expected = recorded.data(row, static_cast<Eigen::Index>(c)) * (units[c] == "rad" ? M_PI / 180 : 1.0);
            ASSERT_NEAR(seen[i].q[c], expected, 1e-12 * std::max(1.0, std::abs(expected))) << who << " t=" << seen[i].time << " " << c;
        }
    }
    EXPECT_NEAR(seen.back().time, recorded.time[recorded.time.size() - 1], 1e-9) << who << " did not see the last frame";
}

}  // namespace

TEST(Client, CppAndPythonReadersSeeTheRecordersFramesInOrderWithLabels) {
    const std::string dir = tempDir("client_agree");
    const std::string instance = "ca" + std::to_string(getpid());
    const std::string pythonOut = dir + "/python.txt";
    std::vector<SeenFrame> cppSeen;
    std::vector<std::string> cppLabels, cppUnits;
    std::string modelName;
    pid_t python = -1;
    const RunResult run = runPipeline(writeConfig(dir, instance, 2, "1"), [&] {
        python = startPython(instance, pythonOut);
        Reader reader = attachSoon(instance);
        cppLabels = reader.getLabels().coordinates;
        cppUnits = reader.getLabels().coordinateUnits;
        modelName = reader.getLabels().modelName;
        cppSeen = readAll(reader);
        EXPECT_EQ(reader.getMissed(), 0u);
    });
    int status = 0;
    waitpid(python, &status, 0);
    ASSERT_EQ(run.exitCode, 0) << run.output;
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "python reader failed";
    const Table recorded = readTable(dir + "/out/q.mot");
    EXPECT_EQ(cppLabels, recorded.labels);
    EXPECT_EQ(modelName, loadOsimModel(data(kCaseJ.model)).name);
    expectSameAsRecorder(cppSeen, recorded, cppUnits, "C++ reader");

    std::vector<std::string> pyLabels;
    std::uint64_t pyMissed = ~0ull;
    const std::vector<SeenFrame> pySeen = parsePython(pythonOut, pyLabels, pyMissed);
    EXPECT_EQ(pyLabels, recorded.labels);
    EXPECT_EQ(pyMissed, 0u);
    expectSameAsRecorder(pySeen, recorded, cppUnits, "Python reader");
    std::printf("recorder %lld frames; C++ reader saw %zu, Python reader saw %zu (from attaching to the end, none missed)\n",
                static_cast<long long>(recorded.time.size()), cppSeen.size(), pySeen.size());
}

// [joint_reactions]: the C API and the Python reader see each frame's joint
// reactions and knee contacts, by name, as the recorder wrote them.
TEST(Client, CAndPythonReadersSeeJointReactionsAndKneeContactsByName) {
    const std::string dir = tempDir("client_reactions");
    const std::string instance = "cr" + std::to_string(getpid());
    const std::string pythonOut = dir + "/python.txt";
    struct CFrame {
        double time;
        std::vector<double> values;  // reactions, then contacts
    };
    std::vector<CFrame> cSeen;
    std::vector<std::string> cNames;
    int hipIndex = -2, lateralIndex = -2, absent = -2;
    pid_t python = -1;
    const std::string sections = "[muscles]\nenabled = true\nreserves = \"" + data("opensim46/caseJ_so/subject01_SO_Actuators.xml") +
                                 "\"\n[joint_reactions]\njoints = [\"hip_r\", \"knee_l\"]\nknee_contact = \"knee_l\"\n";
    const RunResult run = runPipeline(writeConfig(dir, instance, 1, "1", sections), [&] {
        python = startPython(instance, pythonOut, 0, "reactions");
        char error[256] = {};
        rtmsk_client* c = nullptr;
        for (int i = 0; i < 10000 && !c; ++i)
            if (!(c = rtmsk_client_open(instance.c_str(), error, sizeof error))) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        ASSERT_NE(c, nullptr) << error;
        for (std::uint32_t r = 0; r < rtmsk_client_num_reactions(c); ++r) cNames.push_back(rtmsk_client_reaction_name(c, r));
        for (std::uint32_t k = 0; k < rtmsk_client_num_contacts(c); ++k) cNames.push_back(rtmsk_client_contact_name(c, k));
        EXPECT_EQ(rtmsk_client_reaction_name(c, rtmsk_client_num_reactions(c)), nullptr);
        hipIndex = rtmsk_client_find_reaction(c, "hip_r_on_femur_r_in_ground");
        lateralIndex = rtmsk_client_find_contact(c, "knee_l_lateral");
        absent = rtmsk_client_find_reaction(c, "knee_r_on_tibia_r_in_ground");
        rtmsk_client_frame f;
        std::memset(&f, 0, sizeof f);
        f.struct_size = sizeof f;
        while (rtmsk_client_wait(c, &f, 5'000'000'000) == RTMSK_CLIENT_FRAME) {
            if (f.end_of_stream) break;
            CFrame seen{f.time, std::vector<double>(f.reactions, f.reactions + 9 * f.num_reactions)};
            seen.values.insert(seen.values.end(), f.contacts, f.contacts + f.num_contacts);
            cSeen.push_back(seen);
        }
        rtmsk_client_close(c);
    });
    int status = 0;
    waitpid(python, &status, 0);
    ASSERT_EQ(run.exitCode, 0) << run.output;
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "python reader failed";
    const std::vector<std::string> expected = {"hip_r_on_femur_r_in_ground", "knee_l_on_tibia_l_in_ground", "knee_l_medial", "knee_l_lateral"};
    EXPECT_EQ(cNames, expected);
    EXPECT_EQ(hipIndex, 0);
    EXPECT_EQ(lateralIndex, 1);
    EXPECT_EQ(absent, -1);

    Table recorded = readTable(dir + "/out/JointReaction_ReactionLoads.sto");
    const Table contacts = readTable(dir + "/out/knee_contact.sto");
    ASSERT_EQ(recorded.time.size(), contacts.time.size());
    Eigen::MatrixXd both(recorded.data.rows(), recorded.data.cols() + contacts.data.cols());
    both << recorded.data, contacts.data;
    const auto compare = [&](const std::vector<CFrame>& seen, const char* who) {
        ASSERT_GE(seen.size(), 100u) << who << " saw too few frames";
        double worst = 0;
        for (const CFrame& f : seen) {
            const int row = nearestRow(recorded.time, f.time, 1e-9);
            ASSERT_GE(row, 0) << who << ": t=" << f.time << " not recorded";
            ASSERT_EQ(f.values.size(), static_cast<std::size_t>(both.cols())) << who;
            for (Eigen::Index c = 0; c < both.cols(); ++c) worst = std::max(worst, std::abs(f.values[static_cast<std::size_t>(c)] - both(row, c)));
        }
        EXPECT_LT(worst, 1e-6) << who;  // N
        std::printf("%s: %zu frames of joint reactions and knee contacts, worst against the recording %.1e\n", who, seen.size(), worst);
    };
    compare(cSeen, "C API reader");
    std::vector<std::string> pyLabels;
    std::uint64_t pyMissed = ~0ull;
    std::vector<CFrame> pySeen;
    for (const SeenFrame& f : parsePython(pythonOut, pyLabels, pyMissed)) pySeen.push_back({f.time, f.q});
    EXPECT_EQ(pyLabels, expected);
    compare(pySeen, "Python reader");
}

// [gait] with loads.source = "predicted": the C and Python readers see the
// feet by name, each foot's state and its predicted load, as the recorder
// wrote them (gait.sto, predicted_grf.mot).
TEST(Client, CAndPythonReadersSeeTheGaitAndThePredictedLoads) {
    const std::string dir = tempDir("client_gait");
    const std::string instance = "cg" + std::to_string(getpid());
    const std::string pythonOut = dir + "/python.txt";
    struct CFrame {
        double time;
        std::vector<double> values;  // per foot its state (3), then per foot its load (9)
    };
    std::vector<CFrame> cSeen;
    std::vector<std::string> cNames;
    pid_t python = -1;
    std::string config = writeConfig(dir, instance, 1, "1");
    std::string text = readText(config);
    text.replace(text.find("[loads]\n"), 8, "[loads]\nsource = \"predicted\"\n");
    std::ofstream(config) << text;
    const RunResult run = runPipeline(config, [&] {
        python = startPython(instance, pythonOut, 0, "gait");
        char error[256] = {};
        rtmsk_client* c = nullptr;
        for (int i = 0; i < 10000 && !c; ++i)
            if (!(c = rtmsk_client_open(instance.c_str(), error, sizeof error))) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        ASSERT_NE(c, nullptr) << error;
        for (std::uint32_t k = 0; k < rtmsk_client_num_feet(c); ++k) cNames.push_back(rtmsk_client_foot_name(c, k));
        EXPECT_EQ(rtmsk_client_foot_name(c, 2), nullptr);
        rtmsk_client_frame f;
        std::memset(&f, 0, sizeof f);
        f.struct_size = sizeof f;
        while (rtmsk_client_wait(c, &f, 5'000'000'000) == RTMSK_CLIENT_FRAME) {
            if (f.end_of_stream) break;
            if (!f.valid) continue;
            CFrame seen{f.time, std::vector<double>(f.gait, f.gait + 3 * f.num_feet)};
            seen.values.insert(seen.values.end(), f.foot_loads, f.foot_loads + 9 * f.num_feet);
            cSeen.push_back(seen);
        }
        rtmsk_client_close(c);
    });
    int status = 0;
    waitpid(python, &status, 0);
    ASSERT_EQ(run.exitCode, 0) << run.output;
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "python reader failed";
    const std::vector<std::string> expected = {"right", "left"};
    EXPECT_EQ(cNames, expected);
    const Table gait = readTable(dir + "/out/gait.sto"), loads = readTable(dir + "/out/predicted_grf.mot");
    ASSERT_EQ(gait.time.size(), loads.time.size());
    ASSERT_EQ(gait.labels, (std::vector<std::string>{"right_stance", "right_since_event_s", "right_predicted", "left_stance", "left_since_event_s",
                                                     "left_predicted"}));
    Eigen::MatrixXd both(gait.data.rows(), gait.data.cols() + loads.data.cols());
    both << gait.data, loads.data;
    const auto compare = [&](const std::vector<CFrame>& seen, const char* who) {
        ASSERT_GE(seen.size(), 100u) << who << " saw too few frames";
        double worst = 0;
        int stance = 0;
        for (const CFrame& f : seen) {
            const int row = nearestRow(gait.time, f.time, 1e-9);
            ASSERT_GE(row, 0) << who << ": t=" << f.time << " not recorded";
            ASSERT_EQ(f.values.size(), static_cast<std::size_t>(both.cols())) << who;
            for (Eigen::Index c = 0; c < both.cols(); ++c) worst = std::max(worst, std::abs(f.values[static_cast<std::size_t>(c)] - both(row, c)));
            stance += f.values[0] == 1;
        }
        EXPECT_LT(worst, 1e-6) << who;
        EXPECT_GT(stance, 20) << who << ": the right foot never stood";
        std::printf("%s: %zu frames of gait state and predicted loads, worst against the recording %.1e\n", who, seen.size(), worst);
    };
    compare(cSeen, "C API reader");
    std::vector<std::string> pyLabels;
    std::uint64_t pyMissed = ~0ull;
    std::vector<CFrame> pySeen;
    for (const SeenFrame& f : parsePython(pythonOut, pyLabels, pyMissed)) pySeen.push_back({f.time, f.q});
    EXPECT_EQ(pyLabels, expected);
    compare(pySeen, "Python reader");
}

// The output carries each frame's measured markers and plates (for readers
// that show them, as rtmsk view's 3D does): equal to the TRC's at that
// frame's time, in the C++ and the Python reader; the plates hold walk1's
// subject up (some foot is on a plate throughout).
TEST(Client, CppAndPythonReadersSeeTheMeasuredMarkersAndPlates) {
    const std::string dir = tempDir("client_markers");
    const std::string instance = "cm" + std::to_string(getpid());
    const std::string pythonOut = dir + "/python.txt";
    std::vector<SeenFrame> cppSeen;
    std::vector<std::string> names;
    pid_t python = -1;
    const RunResult run = runPipeline(writeConfig(dir, instance, 2, "1"), [&] {
        python = startPython(instance, pythonOut, 0, "markers");
        Reader reader = attachSoon(instance);
        names = reader.getLabels().markers;
        for (;;) {
            const client::Frame* f = reader.waitNext(std::chrono::seconds(5));
            if (!f || (f->flags & pipeline::kEndOfStream)) break;
            const auto& layout = reader.getLayout();
            const double *m = layout.get(*f, client::Field::Markers), *p = layout.get(*f, client::Field::Plates),
                         *e = layout.get(*f, client::Field::PlateEvents);
            ASSERT_TRUE(m && p && e) << "the output carries no markers, plates or plate events";
            SeenFrame seen{f->sequence, f->time, std::vector<double>(m, m + layout.getLength(client::Field::Markers))};
            seen.q.insert(seen.q.end(), p, p + layout.getLength(client::Field::Plates));
            seen.q.insert(seen.q.end(), e, e + layout.getLength(client::Field::PlateEvents));
            cppSeen.push_back(seen);
        }
    });
    int status = 0;
    waitpid(python, &status, 0);
    ASSERT_EQ(run.exitCode, 0) << run.output;
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "python reader failed";
    std::vector<std::string> pyNames;
    std::uint64_t missed = 0;
    const std::vector<SeenFrame> pySeen = parsePython(pythonOut, pyNames, missed);
    EXPECT_EQ(pyNames, names);
    const MarkerTrajectories trc = readTrc(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1.trc"));
    const std::vector<SeenFrame>& cppFrames = cppSeen;
    std::vector<double> cppContacts, pyContacts;
    for (const std::vector<SeenFrame>* seen : {&cppFrames, &pySeen}) {
        const char* who = seen == &cppFrames ? "C++ reader" : "Python reader";
        ASSERT_GE(seen->size(), 100u) << who;
        int held = 0;
        std::vector<double> latestContact(4, -1);  // each plate's latest contact start and end seen
        for (const SeenFrame& f : *seen) {
            ASSERT_EQ(f.q.size(), 3 * names.size() + 18 + 4) << who;
            for (std::size_t k = 0; k < 4; ++k)
                if (std::isfinite(f.q[3 * names.size() + 18 + k])) latestContact[k] = std::max(latestContact[k], f.q[3 * names.size() + 18 + k]);
            const int row = nearestRow(trc.time, f.time, 1e-9);
            ASSERT_GE(row, 0) << who << ": no TRC frame at t = " << f.time;
            for (std::size_t k = 0; k < names.size(); ++k) {
                const int column = trc.findMarker(names[k]);
                ASSERT_GE(column, 0) << names[k];
                for (int a = 0; a < 3; ++a) {
                    const double want = trc.xyz(row, 3 * column + a), got = f.q[3 * k + static_cast<std::size_t>(a)];
                    if (std::isnan(want)) EXPECT_TRUE(std::isnan(got)) << who << " " << names[k];
                    else EXPECT_NEAR(got, want, 1e-12) << who << " " << names[k] << " t = " << f.time;
                }
            }
            const double vertical = f.q[3 * names.size() + 1] + f.q[3 * names.size() + 9 + 1];
            held += vertical > 200 && vertical < 2000;
        }
        std::printf("%s: %zu frames, markers equal to the TRC's, body weight on the plates in %d; latest contacts %g %g %g %g s\n", who,
                    seen->size(), held, latestContact[0], latestContact[1], latestContact[2], latestContact[3]);
        EXPECT_GE(held, static_cast<int>(0.9 * static_cast<double>(seen->size()))) << who;
        // walk1's plates see contacts start and end (each timed by acquisition), the same through both readers.
        EXPECT_GT(*std::max_element(latestContact.begin(), latestContact.end()), 0) << who;
        (seen == &cppFrames ? cppContacts : pyContacts) = latestContact;
    }
    EXPECT_EQ(cppContacts, pyContacts);
    // And they are the plates' own, well inside one of their samples (1/600 s;
    // 3e-6 s here, the marker and load files' time stamps not quite on one
    // grid): the file-replay driver hands acquisition the loads file's every
    // row (timed by the marker frames alone they were up to 2.5 ms off).
    const Table grf = readTable(data("opensim-models/Pipelines/Gait2392_Simbody/subject01_walk1_grf.mot"));
    for (int p = 0; p < 2; ++p) {
        const Eigen::VectorXd vertical = grf.data.col(grf.requireColumn(p == 0 ? "ground_force_vy" : "1_ground_force_vy", "grf"));
        double lastStart = -1, lastEnd = -1;
        for (const GaitEvent& e : detectPlateEvents(grf.time, vertical, p)) (e.type == GaitEventType::HeelStrike ? lastStart : lastEnd) = e.time;
        EXPECT_NEAR(cppContacts[2 * static_cast<std::size_t>(p)], lastStart, 1e-4) << "plate " << p + 1 << "'s last contact start";
        EXPECT_NEAR(cppContacts[2 * static_cast<std::size_t>(p) + 1], lastEnd, 1e-4) << "plate " << p + 1 << "'s last contact end";
    }
}

TEST(Client, ReadersCannotWriteAndACrashedReaderLeavesThePipelineWhole) {
    const std::string dir = tempDir("client_harm");
    const std::string instance = "ch" + std::to_string(getpid());
    int writerStatus = 0, killedStatus = 0;
    const RunResult run = runPipeline(writeConfig(dir, instance, 2, "2"), [&] {
        // A Python reader that attaches, stalls, and is killed mid-run.
        const pid_t python = startPython(instance, dir + "/killed.txt", 30);
        // A reader that tries to write into the frame it was given.
        const pid_t writer = fork();
        if (writer == 0) {
            Reader reader = attachSoon(instance);
            std::uint64_t position = 0;
            const client::Frame* f = reader.peekNext(std::chrono::seconds(10), position);
            if (!f) _exit(3);
            const_cast<double*>(reader.getLayout().get(*f, client::Field::Q))[0] = 42.0;  // must fault: the mapping is read-only
            _exit(0);
        }
        waitpid(writer, &writerStatus, 0);
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        kill(python, SIGKILL);
        waitpid(python, &killedStatus, 0);
    });
    EXPECT_TRUE(WIFSIGNALED(writerStatus) && WTERMSIG(writerStatus) == SIGSEGV) << "a reader wrote into the pipeline's memory";
    EXPECT_TRUE(WIFSIGNALED(killedStatus) && WTERMSIG(killedStatus) == SIGKILL);
    ASSERT_EQ(run.exitCode, 0) << run.output;
    const Table recorded = readTable(dir + "/out/q.mot");
    EXPECT_EQ(recorded.time.size(), 151) << run.output;  // every frame of the trial
    EXPECT_EQ(readAccount(run.output).dropped, 0u) << run.output;
}

TEST(Client, SaysWhenNoPipelineRunsAndReattachesWhenOneStarts) {
    const std::string instance = "cn" + std::to_string(getpid());
    try {
        Reader r(instance);
        FAIL() << "attached to a pipeline that does not exist";
    } catch (const client::NotRunning& e) {
        EXPECT_NE(std::string(e.what()).find("no rtmsk pipeline '" + instance + "' is running"), std::string::npos) << e.what();
    }
    char error[256] = {};
    EXPECT_EQ(rtmsk_client_open(instance.c_str(), error, sizeof error), nullptr);
    EXPECT_NE(std::string(error).find("is running"), std::string::npos) << error;

    // Two runs under one name; one reader follows both.
    const std::string dirA = tempDir("client_first"), dirB = tempDir("client_second");
    std::uint64_t firstGeneration = 0, secondGeneration = 0;
    std::size_t firstFrames = 0, secondFrames = 0;
    std::optional<Reader> reader;
    const RunResult a = runPipeline(writeConfig(dirA, instance, 1, "4"), [&] {
        reader.emplace(attachSoon(instance));
        firstGeneration = reader->getGeneration();
        firstFrames = readAll(*reader).size();
    });
    ASSERT_EQ(a.exitCode, 0) << a.output;
    EXPECT_FALSE(reader->isRunning());
    const RunResult b = runPipeline(writeConfig(dirB, instance, 1, "4"), [&] {
        secondFrames = readAll(*reader).size();
        secondGeneration = reader->getGeneration();
    });
    ASSERT_EQ(b.exitCode, 0) << b.output;
    EXPECT_GT(firstFrames, 50u);
    EXPECT_GT(secondFrames, 50u) << "the reader did not follow the restarted pipeline";
    EXPECT_NE(firstGeneration, secondGeneration);
}
