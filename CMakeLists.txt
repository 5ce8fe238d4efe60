cmake_minimum_required(VERSION 3.20)
project(roughgas C)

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

add_compile_options(-Wall -Wextra -Werror -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE)
set(CMAKE_C_FLAGS_RELEASE "-O2 -DNDEBUG")
if(RG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(GSL REQUIRED IMPORTED_TARGET gsl)
pkg_check_modules(JANSSON REQUIRED IMPORTED_TARGET jansson)
pkg_check_modules(SQLITE REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
pkg_check_modules(CURL REQUIRED IMPORTED_TARGET libcurl)
find_package(Threads REQUIRED)

# core/: the physics. GSL + libm (+ jansson for the job/result document codec).
file(GLOB RG_CORE_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/*.c)
add_library(rgcore STATIC ${RG_CORE_SRC})
target_include_directories(rgcore PUBLIC ${CMAKE_SOURCE_DIR}/core)
target_link_libraries(rgcore PUBLIC PkgConfig::GSL PkgConfig::JANSSON Threads::Threads m)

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

# server/: roughgasd. Everything but main.c goes in a library so tests can link the store.
file(GLOB RG_SERVER_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/*.c)
list(FILTER RG_SERVER_SRC EXCLUDE REGEX ".*/server/main\\.c$")
if(EXISTS ${CMAKE_SOURCE_DIR}/server/main.c)
  add_library(rgserver STATIC ${RG_SERVER_SRC} ${RG_SCHEMA_C})
  target_include_directories(rgserver PUBLIC ${CMAKE_SOURCE_DIR}/server)
  target_link_libraries(rgserver PUBLIC rgcore PkgConfig::SQLITE PkgConfig::MHD)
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

# tests/: each tests/test_*.c is one ctest; it gets the two binaries' paths as arguments.
# tests/test_*.sh likewise, run with bash.
enable_testing()
file(GLOB RG_TEST_SRC CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.c)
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
  set_tests_properties(${name} PROPERTIES TIMEOUT 600)
endforeach()
file(GLOB RG_TEST_SH CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.sh)
foreach(src ${RG_TEST_SH})
  get_filename_component(name ${src} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${src} ${CMAKE_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES TIMEOUT 600)
endforeach()
