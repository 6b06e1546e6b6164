// Text kernels and meta-kernels (Kernel Required Reading).
#include "aga/ephemeris/text_kernel.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "aga/ephemeris/ephemeris.hpp"
#include "aga/ephemeris/errors.hpp"
#include "aga/ephemeris/time_scales.hpp"
#include "test_helpers.hpp"

using namespace aga::ephemeris;

TEST(TextKernel, ParsesValuesArraysStringsDatesAndAppends) {
    KernelPool p;
    p.load_text(R"(KPL/PCK
This is a comment: A = 5 is not data.
\begindata
   A = 1.5D3
   B = ( 1, 2 3
         -4.5d-1 )
   B += 7
   S = ( 'it''s', 'two words' )
   S += 'more'
   T = @2000-JAN-01/12:00:00
   U = @1972-JAN-1
   BODY499_RADII = ( 3396.19 3396.19 3376.20 )
\begintext
   NOT = 3
\begindata
   A = 2
)",
                "inline");
    EXPECT_EQ(p.numbers("A"), std::vector<double>{2.0});  // = replaces
    EXPECT_EQ(p.numbers("B"), (std::vector<double>{1, 2, 3, -0.45, 7}));
    EXPECT_EQ(p.strings("S"), (std::vector<std::string>{"it's", "two words", "more"}));
    EXPECT_FALSE(p.has("NOT"));
    EXPECT_EQ(p.numbers("BODY499_RADII").size(), 3u);
    EXPECT_DOUBLE_EQ(*p.number("T"), 0.0);
}

TEST(TextKernel, AtDateWithTimeOfDay) {
    KernelPool p;
    p.load_text("\\begindata\nT = @2000-01-02T12:00:00\nU = @1972-JAN-1\n", "inline");
    EXPECT_DOUBLE_EQ(*p.number("T"), 86400.0);
    // 1972-01-01T00:00 is 10227.5 days before J2000: formal calendar seconds, no leap seconds.
    EXPECT_DOUBLE_EQ(*p.number("U"), -10227.5 * 86400.0);
}

TEST(TextKernel, ErrorsNameTheOriginAndLine) {
    KernelPool p;
    try {
        p.load_text("\\begindata\nA = 1\nB = ( 1 2 \nC = 'x' )\n", "bad.tk");
        FAIL();
    } catch (const KernelFormatError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("bad.tk"), std::string::npos) << m;
        EXPECT_NE(m.find("line 4"), std::string::npos) << m;
        EXPECT_NE(m.find("'C'"), std::string::npos) << m;
    }
    EXPECT_THROW(p.load_text("\\begindata\nA = ( 1 2\n", "x"), KernelFormatError);
    EXPECT_THROW(p.load_text("\\begindata\nA = ( 1 'two' )\n", "x"), KernelFormatError);
    EXPECT_THROW(p.load_text("\\begindata\nA = 1.2.3\n", "x"), KernelFormatError);
    EXPECT_THROW(p.load_text("\\begindata\nA = 'open\n", "x"), KernelFormatError);
    EXPECT_FALSE(p.has("A"));  // a failed load leaves the pool unchanged
}

TEST(TextKernel, LoadsRealLskAndPck) {
    KernelPool p;
    p.load_file(aga_test::kernel("naif0012.tls"));
    p.load_file(aga_test::kernel("pck00010.tpc"));
    p.load_file(aga_test::kernel("gm_de431.tpc"));
    EXPECT_EQ(p.numbers("DELTET/DELTA_AT").size(), 2u * 28u);
    EXPECT_DOUBLE_EQ(*p.number("DELTET/K"), 1.657e-3);
    EXPECT_EQ(p.numbers("BODY499_POLE_RA"), (std::vector<double>{317.68143, -0.1061, 0.0}));
    EXPECT_NEAR(*p.number("BODY499_GM"), 42828.37, 0.01);
}

TEST(MetaKernel, PathSymbolsAndKernelsToLoad) {
    const auto dir = std::filesystem::temp_directory_path() / "aga_eph_meta_test";
    std::filesystem::create_directories(dir);
    const auto meta = dir / "test.tm";
    {
        std::ofstream f(meta);
        f << "KPL/MK\n\\begindata\n"
          << "PATH_VALUES = ( '" << AGA_TEST_DATA_DIR << "/kernels' )\n"
          << "PATH_SYMBOLS = ( 'K' )\n"
          << "KERNELS_TO_LOAD = ( '$K/naif0012.tls', '$K/de405s_little+', 'endian.bsp',\n"
          << "                    '$K/pck00010.tpc' )\n\\begintext\n";
    }
    Ephemeris e;
    e.load(meta.string());
    EXPECT_TRUE(e.has_spk());
    EXPECT_FALSE(e.time_model().is_builtin());
    EXPECT_EQ(e.segments().size(), 15u);
    EXPECT_EQ(e.loaded_files().size(), 4u);
    const SourcedState s = e.state("EARTH", "SUN", 0.0);
    EXPECT_EQ(s.source, "de405s_littleendian.bsp");
    std::filesystem::remove_all(dir);
}

TEST(MetaKernel, MissingKernelNamesTheFile) {
    const auto meta = std::filesystem::temp_directory_path() / "aga_eph_missing.tm";
    {
        std::ofstream f(meta);
        f << "\\begindata\nKERNELS_TO_LOAD = ( '/nonexistent/dir/de999.bsp' )\n";
    }
    Ephemeris e;
    try {
        e.load(meta.string());
        FAIL();
    } catch (const KernelFormatError& ex) {
        EXPECT_NE(std::string(ex.what()).find("de999.bsp"), std::string::npos) << ex.what();
    }
    std::filesystem::remove(meta);
}

TEST(MetaKernel, FolderOfKernels) {
    Ephemeris e;
    const auto dir = std::filesystem::temp_directory_path() / "aga_eph_folder_test";
    std::filesystem::create_directories(dir);
    for (const char* n : {"naif0012.tls", "de405s_littleendian.bsp", "de430sub.bsp"})
        std::filesystem::copy_file(aga_test::kernel(n), dir / n,
                                   std::filesystem::copy_options::overwrite_existing);
    e.load(dir.string());
    EXPECT_EQ(e.loaded_files().size(), 3u);
    EXPECT_FALSE(e.time_model().is_builtin());
    // de430sub.bsp sorts after de405s: it wins inside its coverage.
    const double et = (2454373.5 - 2451545.0) * 86400.0;
    EXPECT_EQ(e.state("EARTH BARYCENTER", "SSB", et).source, "de430sub.bsp");
    std::filesystem::remove_all(dir);
}

TEST(MetaKernel, ShippedTemplateParses) {
    KernelPool p;
    p.load_file(std::string(AGA_SOURCE_DIR) + "/kernels/meta.tm.template");
    EXPECT_EQ(p.strings("PATH_SYMBOLS"), std::vector<std::string>{"KERNELS"});
    EXPECT_EQ(p.strings("PATH_VALUES"), std::vector<std::string>{"@KERNELS_DIR@"});
    const auto k = p.strings("KERNELS_TO_LOAD");
    ASSERT_EQ(k.size(), 5u);
    EXPECT_EQ(k[0], "$KERNELS/naif0012.tls");
    EXPECT_EQ(k[3], "$KERNELS/de440s.bsp");
}
