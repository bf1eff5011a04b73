// Text echoed in messages: cut short, non-printable bytes escaped.
#include "mealassist/common/text.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using mealassist::printable_excerpt;

TEST(PrintableExcerpt, ShortPrintableTextIsUnchanged) {
  EXPECT_EQ(printable_excerpt("12.5 abc"), "12.5 abc");
  EXPECT_EQ(printable_excerpt(""), "");
}

TEST(PrintableExcerpt, LongTextIsCutAt80CharactersAndSaysHowLongItWas) {
  const std::string cut = printable_excerpt(std::string(5 << 20, 'z'));
  EXPECT_EQ(cut, std::string(80, 'z') + "... (5242880 bytes)");
  EXPECT_EQ(printable_excerpt(std::string(80, 'z')), std::string(80, 'z'));
}

TEST(PrintableExcerpt, ControlBinaryAndNonAsciiBytesAreEscaped) {
  EXPECT_EQ(printable_excerpt(std::string("a\tb\nc\x1b[31m\x00\xff\\", 13)),
            "a\\tb\\nc\\x1B[31m\\x00\\xFF\\\\");
  // An escape is never cut in half.
  const std::string e = printable_excerpt(std::string(79, 'x') + "\x01", 80);
  EXPECT_EQ(e, std::string(79, 'x') + "... (80 bytes)");
}

}  // namespace

TEST(HtmlEscape, TheFourSpecialCharactersBecomeReferencesAndTheRestStays) {
  EXPECT_EQ(mealassist::html_escape("a < b && c > \"d\""),
            "a &lt; b &amp;&amp; c &gt; &quot;d&quot;");
  EXPECT_EQ(mealassist::html_escape("plain 'text' 100 %"), "plain 'text' 100 %");
  EXPECT_EQ(mealassist::html_escape(""), "");
}
