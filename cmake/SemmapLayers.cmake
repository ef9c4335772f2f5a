# The module order, lowest first: a module links and includes only the modules of the layers
# before its own (and itself). Modules of one layer do not use each other.
#
#   core -> geometry -> recording -> nav, segmentation -> mapping
#        -> sim, dataset, language, localization
#        -> eval
#        -> proto (links geometry only: the leaf the client stands on)
#        -> store -> app, client -> http -> service
set(SEMMAP_LAYERS
  "core"
  "geometry"
  "recording"
  "nav segmentation"
  "mapping"
  "sim dataset language localization"
  "eval"
  "proto"
  "store"
  "app client"
  "http"
  "service")

# The layer index of a module, or -1.
function(semmap_layer_of module out)
  set(index 0)
  foreach(layer IN LISTS SEMMAP_LAYERS)
    string(REPLACE " " ";" modules "${layer}")
    if(module IN_LIST modules)
      set(${out} ${index} PARENT_SCOPE)
      return()
    endif()
    math(EXPR index "${index} + 1")
  endforeach()
  set(${out} -1 PARENT_SCOPE)
endfunction()

# Fails the configuration when a module's library links a semmap library of its own layer or
# above. Call once every target exists.
function(semmap_check_layers)
  foreach(layer IN LISTS SEMMAP_LAYERS)
    string(REPLACE " " ";" modules "${layer}")
    foreach(module IN LISTS modules)
      set(target semmap_${module})
      if(NOT TARGET ${target})
        message(FATAL_ERROR "the module order names ${module}, but there is no target ${target}")
      endif()
      semmap_layer_of(${module} own)
      get_target_property(links ${target} LINK_LIBRARIES)
      get_target_property(interface ${target} INTERFACE_LINK_LIBRARIES)
      foreach(lib IN LISTS links interface)
        string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" lib "${lib}")
        if(NOT lib MATCHES "^semmap_(.*)$")
          continue()
        endif()
        string(REGEX REPLACE "^semmap_" "" used "${lib}")
        semmap_layer_of(${used} theirs)
        # The wrappers of third-party packages (semmap_pcl, semmap_rosbag, ...) and the shared
        # compile options are interface targets outside the order.
        get_target_property(type ${lib} TYPE)
        if(theirs LESS 0 AND type STREQUAL "INTERFACE_LIBRARY")
          continue()
        endif()
        if(theirs LESS 0 OR NOT theirs LESS own)
          message(FATAL_ERROR "${target} links ${lib}, which is not below it in the module "
                              "order (cmake/SemmapLayers.cmake)")
        endif()
      endforeach()
    endforeach()
  endforeach()
endfunction()
