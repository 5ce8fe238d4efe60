cmake_minimum_required(VERSION 3.20)
project(roughgas VERSION 0.5.0 LANGUAGES C)

# One build for everything. `make` configures build/ (Release), `make test` configures
# build/sanitize with RG_SANITIZE=ON and runs ctest there.
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(RG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(RG_TSAN "Build with ThreadSanitizer (make tsan: build/tsan, the concurrency tests)" OFF)
if(RG_SANITIZE AND RG_TSAN)
  message(FATAL_ERROR "RG_SANITIZE (ASan+UBSan) and RG_TSAN (ThreadSanitizer) cannot be combined: "
                      "one build directory each (make test: build/sanitize, make tsan: build/tsan)")
endif()

add_compile_options(-Wall -Wextra -Werror -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE)
set(CMAKE_C_FLAGS_RELEASE "-O2 -DNDEBUG")
if(RG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RG_TSAN)
  # -O1 over the Debug -O0: ThreadSanitizer is slow enough as it is.
  add_compile_options(-fsanitize=thread -O1 -g -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
# libFuzzer (clang only; scripts/fuzz.sh, make fuzz): everything instrumented for coverage with
# ASan+UBSan, and one program per tests/fuzz/fuzz_*.c (the tests are not built there).
option(RG_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)
if(RG_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

# The libraries, each with the oldest version roughgas works with (Debian 12 has all of them:
# sqlite3 3.40.1, jansson 2.14, libmicrohttpd 0.9.75, gsl 2.7.1, libcurl 7.88.1).
find_package(PkgConfig REQUIRED)
macro(rg_require_module prefix module min why debian)
  pkg_check_modules(${prefix} QUIET IMPORTED_TARGET "${module}>=${min}")
  if(NOT ${prefix}_FOUND)
    execute_process(COMMAND ${PKG_CONFIG_EXECUTABLE} --modversion ${module}
                    OUTPUT_VARIABLE rg_have ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE rg_rc)
    if(rg_rc EQUAL 0)
      set(rg_have "version ${rg_have} is installed")
    else()
      set(rg_have "pkg-config does not find it")
    endif()
    message(FATAL_ERROR "roughgas needs ${module} >= ${min} (${why}); ${rg_have}. "
                        "On Debian 12: apt-get install ${debian}")
  endif()
  message(STATUS "${module} ${${prefix}_VERSION} (needs >= ${min})")
endmacro()
rg_require_module(GSL gsl 2.6 "the GS theory's solvers" libgsl-dev)
rg_require_module(JANSSON jansson 2.13 "job and result documents" libjansson-dev)
rg_require_module(SQLITE sqlite3 3.35 "the store uses RETURNING" libsqlite3-dev)
rg_require_module(MHD libmicrohttpd 0.9.71 "the HTTP API of roughgasd" libmicrohttpd-dev)
rg_require_module(CURL libcurl 7.68 "the HTTP client in roughgas" libcurl4-openssl-dev)
rg_require_module(GNUTLS gnutls 3.6 "token hashes, random tokens, the checkpoints' checksum" libgnutls28-dev)
find_package(Threads REQUIRED)
include(GNUInstallDirs)

# core/physics/: the physics (collision rule, estimators, GS theory, DSMC, RNG): GSL and libm,
# no JSON. core/: the job/document layer above it (parameters, engines, result documents),
# which adds jansson.
file(GLOB RG_PHYSICS_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/physics/*.c)
add_library(rgphysics STATIC ${RG_PHYSICS_SRC})
target_include_directories(rgphysics PUBLIC ${CMAKE_SOURCE_DIR}/core/physics)
target_link_libraries(rgphysics PUBLIC PkgConfig::GSL Threads::Threads m)
# The MD's inner loops without errno after sqrt nor traps assumed of FP operations: the same
# IEEE results, bit for bit, in fewer instructions (docs/DESIGN.md, "MD speed").
set_source_files_properties(${CMAKE_SOURCE_DIR}/core/physics/md.c PROPERTIES
                            COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
file(GLOB RG_CORE_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/*.c)
add_library(rgcore STATIC ${RG_CORE_SRC})
target_include_directories(rgcore PUBLIC ${CMAKE_SOURCE_DIR}/core)
# (GnuTLS: the SHA-256 of the checkpoint file, core/checkpoint.c)
target_link_libraries(rgcore PUBLIC rgphysics PkgConfig::JANSSON PkgConfig::GNUTLS)
target_compile_definitions(rgcore PUBLIC RG_VERSION="${PROJECT_VERSION}")

# schema/: every NNN_*.sql file, in order, embedded as C strings (migration NNN sets user_version NNN).
file(GLOB RG_SCHEMA_SQL CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/schema/*.sql)
list(SORT RG_SCHEMA_SQL)
# (a ';' in a custom command would split its argument: the list travels joined with '|')
string(REPLACE ";" "|" RG_SCHEMA_SQL_ARG "${RG_SCHEMA_SQL}")
set(RG_SCHEMA_C ${CMAKE_BINARY_DIR}/generated/schema_sql.c)
add_custom_command(
  OUTPUT ${RG_SCHEMA_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${RG_SCHEMA_C} "-DFILES=${RG_SCHEMA_SQL_ARG}" -P ${CMAKE_SOURCE_DIR}/schema/embed.cmake
  DEPENDS ${RG_SCHEMA_SQL} ${CMAKE_SOURCE_DIR}/schema/embed.cmake
  COMMENT "Embedding schema/*.sql"
  VERBATIM)

# server/web/: the web page of roughgasd (server/web.c), its files and the chart library
# (Debian's libjs-dygraphs) embedded in the binary, so that nothing is fetched at run time.
find_file(RG_DYGRAPHS_JS dygraph.min.js PATHS /usr/share/javascript/dygraphs NO_DEFAULT_PATH)
find_file(RG_DYGRAPHS_CSS dygraph.min.css PATHS /usr/share/javascript/dygraphs NO_DEFAULT_PATH)
if(NOT RG_DYGRAPHS_JS OR NOT RG_DYGRAPHS_CSS)
  message(FATAL_ERROR "roughgasd's web page needs the chart library dygraphs "
                      "(/usr/share/javascript/dygraphs/dygraph.min.js). On Debian 12: apt-get install libjs-dygraphs")
endif()
file(GLOB RG_WEB_OWN CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/web/*.html
     ${CMAKE_SOURCE_DIR}/server/web/*.js ${CMAKE_SOURCE_DIR}/server/web/*.css)
list(SORT RG_WEB_OWN)
set(RG_WEB_ARG "dygraph.min.js=${RG_DYGRAPHS_JS}|dygraph.min.css=${RG_DYGRAPHS_CSS}")
foreach(f ${RG_WEB_OWN})
  get_filename_component(base ${f} NAME)
  string(APPEND RG_WEB_ARG "|${base}=${f}")
endforeach()
set(RG_WEB_C ${CMAKE_BINARY_DIR}/generated/web_files.c)
add_custom_command(
  OUTPUT ${RG_WEB_C}
  COMMAND ${CMAKE_COMMAND} -DOUT=${RG_WEB_C} "-DFILES=${RG_WEB_ARG}" -P ${CMAKE_SOURCE_DIR}/server/web/embed.cmake
  DEPENDS ${RG_WEB_OWN} ${RG_DYGRAPHS_JS} ${RG_DYGRAPHS_CSS} ${CMAKE_SOURCE_DIR}/server/web/embed.cmake
  COMMENT "Embedding server/web/ and dygraphs"
  VERBATIM)

# server/: roughgasd. Everything but main.c goes in a library so tests can link the store.
file(GLOB RG_SERVER_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/*.c)
list(FILTER RG_SERVER_SRC EXCLUDE REGEX ".*/server/main\\.c$")
if(EXISTS ${CMAKE_SOURCE_DIR}/server/main.c)
  add_library(rgserver STATIC ${RG_SERVER_SRC} ${RG_SCHEMA_C} ${RG_WEB_C})
  target_include_directories(rgserver PUBLIC ${CMAKE_SOURCE_DIR}/server)
  target_link_libraries(rgserver PUBLIC rgcore PkgConfig::SQLITE PkgConfig::MHD PkgConfig::GNUTLS)
  add_executable(roughgasd ${CMAKE_SOURCE_DIR}/server/main.c)
  target_link_libraries(roughgasd PRIVATE rgserver)
endif()

# client/: roughgas (run --local, and the HTTP client over libcurl).
file(GLOB RG_CLIENT_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/client/*.c)
add_executable(roughgas ${RG_CLIENT_SRC})
target_link_libraries(roughgas PRIVATE rgcore PkgConfig::CURL)

# bench/: each bench/*.c is one program (never part of the test pass).
file(GLOB RG_BENCH_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.c)
foreach(src ${RG_BENCH_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE rgcore PkgConfig::CURL PkgConfig::SQLITE)
endforeach()

if(RG_FUZZ)
  file(GLOB RG_FUZZ_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/fuzz/fuzz_*.c)
  foreach(src ${RG_FUZZ_SRC})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE rgserver)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# tests/: each tests/test_*.c is one ctest; it gets the two binaries' paths as arguments.
# tests/test_*.sh likewise, run with bash. Every test has one row in RG_TEST_LABELS (configure
# fails for a test without a row, and for a row without a test): its name, then its labels:
#   fast | slow  exactly one: fast runs in under ~5 s in the ASan build (make test-fast)
#   physics      the engines' numbers (core/)
#   api          the job and result contract, the daemon and its HTTP API (server/)
#   cli          the roughgas binary
#   concurrency  exercises a thread pool (the daemon's workers, the DSMC threads): make tsan
# Exit status 77 means Skipped (rg_test_skip in tests/testlib.h): the test cannot run here.
set(RG_TEST_LABELS
  "test_api              api concurrency slow"
  "test_api_concurrency  api concurrency slow"
  "test_api_tables       api fast"
  "test_api_units        api fast"
  "test_checkpoint       physics api fast"
  "test_checkpoint_api   api concurrency slow"
  "test_client           api cli concurrency slow"
  "test_client_net       api cli slow"
  "test_cli_help         cli fast"
  "test_collision        physics fast"
  "test_dsmc             physics concurrency slow"
  "test_dsmc_gs          physics slow"
  "test_dsmc_hcs         physics slow"
  "test_dsmc_longrun     physics slow"
  "test_dsmc_moments     physics fast"
  "test_dsmc_simd        physics fast"
  "test_golden           physics api fast"
  "test_http_flood       api concurrency slow"
  "test_http_slow        api concurrency slow"
  "test_http_strict      api fast"
  "test_interests        api fast"
  "test_figure           physics api cli slow"
  "test_fulldisk         api slow"
  "test_fuzz             api slow"
  "test_gs_cli           physics cli fast"
  "test_gs_evolve        physics fast"
  "test_gs_job           physics api fast"
  "test_gs_moments       physics fast"
  "test_gs_reference     physics fast"
  "test_gs_stationary    physics fast"
  "test_md               physics concurrency slow"
  "test_shared           api concurrency slow"
  "test_store_migrate    api fast"
  "test_storage          api slow"
  "test_storage_api      api fast"
  "test_web              api slow"
  "test_web_pages        api fast"
  "test_moments_simd     physics fast"
  "test_params           api fast"
  "test_precision        physics api concurrency slow"
  "test_reproduce        api cli slow"
  "test_resume           physics api concurrency slow"
  "test_slurm            api concurrency slow"
  "test_toy_engine       physics api fast"
)
set(RG_KNOWN_LABELS fast slow physics api cli concurrency)
set(RG_LABELLED_TESTS "")
foreach(row IN LISTS RG_TEST_LABELS)
  separate_arguments(row UNIX_COMMAND "${row}")
  list(POP_FRONT row name)
  foreach(label IN LISTS row)
    if(NOT label IN_LIST RG_KNOWN_LABELS)
      message(FATAL_ERROR "RG_TEST_LABELS: ${name} has the label '${label}', not one of ${RG_KNOWN_LABELS}")
    endif()
  endforeach()
  set(speed ${row})
  list(FILTER speed INCLUDE REGEX "^(fast|slow)$")
  list(LENGTH speed nspeed)
  if(NOT nspeed EQUAL 1)
    message(FATAL_ERROR "RG_TEST_LABELS: ${name} needs exactly one of the labels fast, slow")
  endif()
  set(RG_LABELS_${name} ${row})
  list(APPEND RG_LABELLED_TESTS ${name})
endforeach()
# What every test gets: its labels, 77 = skipped, and under ThreadSanitizer the reports of every
# process (the test and the daemons it starts) as files build/tsan/tsan-reports/TEST.PID.
set(RG_ALL_TESTS "")
function(rg_test_properties name)
  if(NOT DEFINED RG_LABELS_${name})
    message(FATAL_ERROR "tests/${name}: no row in RG_TEST_LABELS (CMakeLists.txt); add one: "
                        "fast or slow, and physics/api/cli/concurrency")
  endif()
  set_tests_properties(${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77
                                          LABELS "${RG_LABELS_${name}}")
  if(RG_TSAN)
    set_tests_properties(${name} PROPERTIES ENVIRONMENT
      "TSAN_OPTIONS=log_path=${CMAKE_BINARY_DIR}/tsan-reports/${name} second_deadlock_stack=1 suppressions=${CMAKE_SOURCE_DIR}/scripts/tsan.supp")
  endif()
endfunction()
enable_testing()
file(GLOB RG_TEST_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.c)
# test_toy_engine links the core built once more with a toy engine's row (docs/DESIGN.md,
# "Adding an engine"): its own library, not rgcore.
list(FILTER RG_TEST_SRC EXCLUDE REGEX ".*/tests/test_toy_engine\\.c$")
add_library(rgcore_toy STATIC EXCLUDE_FROM_ALL ${RG_CORE_SRC} ${CMAKE_SOURCE_DIR}/tests/toy_engine.c)
target_include_directories(rgcore_toy PUBLIC ${CMAKE_SOURCE_DIR}/core ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(rgcore_toy PUBLIC rgphysics PkgConfig::JANSSON PkgConfig::GNUTLS)
target_compile_definitions(rgcore_toy PUBLIC RG_VERSION="${PROJECT_VERSION}"
                           RG_EXTRA_KIND=RG_KIND_TOY RG_EXTRA_ENGINE_H="toy_engine.h")
add_executable(test_toy_engine ${CMAKE_SOURCE_DIR}/tests/test_toy_engine.c ${CMAKE_SOURCE_DIR}/tests/testlib.c)
target_link_libraries(test_toy_engine PRIVATE rgcore_toy)
add_test(NAME test_toy_engine COMMAND test_toy_engine ${CMAKE_BINARY_DIR})
rg_test_properties(test_toy_engine)
list(APPEND RG_ALL_TESTS test_toy_engine)
foreach(src ${RG_TEST_SRC})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} ${CMAKE_SOURCE_DIR}/tests/testlib.c ${CMAKE_SOURCE_DIR}/tests/testlib_http.c)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE RG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE rgcore PkgConfig::CURL)
  if(TARGET rgserver)
    target_link_libraries(${name} PRIVATE rgserver)
    add_dependencies(${name} roughgasd)
  endif()
  add_dependencies(${name} roughgas)
  add_test(NAME ${name} COMMAND ${name} ${CMAKE_BINARY_DIR})
  rg_test_properties(${name})
  list(APPEND RG_ALL_TESTS ${name})
endforeach()
file(GLOB RG_TEST_SH CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.sh)
foreach(src ${RG_TEST_SH})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src} ${CMAKE_BINARY_DIR})
  rg_test_properties(${name})
  list(APPEND RG_ALL_TESTS ${name})
endforeach()
# test_dsmc_longrun keeps two threads busy for minutes: ctest -j counts it as two slots, so that
# it never runs beside test_api, whose timed checks (a DSMC job past 1 % within 120 s, a cancel
# within 1 s) fail on a 2-core machine shared with it under ASan.
if(TEST test_dsmc_longrun)
  set_tests_properties(test_dsmc_longrun PROPERTIES PROCESSORS 2)
endif()
# test_checkpoint_api restarts daemons some twenty times around seconds-long jobs: about 2
# minutes alone under ASan, but past 600 s on a machine loaded 15-fold; its checks have no
# timing, only this budget is widened.
if(TEST test_checkpoint_api)
  set_tests_properties(test_checkpoint_api PROPERTIES TIMEOUT 1500)
endif()
foreach(name IN LISTS RG_LABELLED_TESTS)
  if(NOT name IN_LIST RG_ALL_TESTS)
    message(FATAL_ERROR "RG_TEST_LABELS (CMakeLists.txt) has a row for ${name}, but there is no "
                        "tests/${name}.c or tests/${name}.sh: remove the row")
  endif()
endforeach()

# install: make install PREFIX=DIR (default /usr/local), or cmake --install build.
install(TARGETS roughgas RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${RG_SCHEMA_SQL} DESTINATION ${CMAKE_INSTALL_DATADIR}/roughgas/schema)
# (glob: docs/ need not exist; CONFIGURE_DEPENDS sees them come and go)
file(GLOB RG_DOCS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/docs/*.md)
install(FILES ${CMAKE_SOURCE_DIR}/README.md ${RG_DOCS} DESTINATION ${CMAKE_INSTALL_DOCDIR})
if(TARGET roughgasd)
  install(TARGETS roughgasd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # The systemd unit, its ExecStart in this prefix's bin/ (lib/systemd/system: where packaged
  # units go; systemd also reads /usr/local/lib/systemd/system, /etc/systemd/system).
  set(bindir ${CMAKE_INSTALL_FULL_BINDIR})
  configure_file(${CMAKE_SOURCE_DIR}/dist/roughgasd.service.in
                 ${CMAKE_BINARY_DIR}/dist/roughgasd.service @ONLY)
  install(FILES ${CMAKE_BINARY_DIR}/dist/roughgasd.service DESTINATION lib/systemd/system)
endif()
