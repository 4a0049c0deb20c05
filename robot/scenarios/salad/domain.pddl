; The salad-making domain of the paper (Agostini et al., Sec. IV, Fig. 7):
; pick_place, cut, pour, drop and stir. Each operator's preconditions use the
; affordance predicates of ROAR's predicate table (Table II and the rows of
; knowledge.csv) next to state predicates (on, in, free, cut, stirred, ...).
;
; The affordance predicates are declared on the next line; ROAR's client adds
; their facts for the problem's and the scene's objects from the server, so
; problems never list them:
; roar:affordances PPObj PPFrom PPto cutObj cutWith cutOn pourObj pourFrom pourTo dropObj dropFrom dropTo stirObj stirWith
(define (domain salad)
  (:requirements :strips :typing :negative-preconditions)
  (:types hand thing)
  (:predicates
    ; affordances (from ROAR)
    (PPObj ?o - thing) (PPFrom ?o - thing) (PPto ?o - thing)
    (cutObj ?o - thing) (cutWith ?o - thing) (cutOn ?o - thing)
    (pourObj ?o - thing) (pourFrom ?o - thing) (pourTo ?o - thing)
    (dropObj ?o - thing) (dropFrom ?o - thing) (dropTo ?o - thing)
    (stirObj ?o - thing) (stirWith ?o - thing)
    ; state
    (on ?o - thing ?s - thing)
    (in ?o - thing ?c - thing)
    (free ?h - hand)
    (cut ?o - thing)
    (filled ?c - thing)
    (stirred ?c - thing))

  ; Pick an object from one place and put it on another.
  (:action pick_place
    :parameters (?obj - thing ?hand - hand ?from - thing ?to - thing)
    :precondition (and (PPObj ?obj) (PPFrom ?from) (PPto ?to) (free ?hand)
                       (on ?obj ?from) (not (on ?obj ?to)) (not (= ?from ?to)))
    :effect (and (on ?obj ?to) (not (on ?obj ?from))))

  ; Cut an object lying on a cutting surface with a tool.
  (:action cut
    :parameters (?obj - thing ?with - thing ?on - thing)
    :precondition (and (cutObj ?obj) (cutWith ?with) (cutOn ?on) (on ?obj ?on) (not (cut ?obj)))
    :effect (cut ?obj))

  ; Pour a liquid from its container into another one.
  (:action pour
    :parameters (?obj - thing ?hand - hand ?from - thing ?to - thing)
    :precondition (and (pourObj ?obj) (pourFrom ?from) (pourTo ?to) (free ?hand) (in ?obj ?from))
    :effect (and (in ?obj ?to) (not (in ?obj ?from)) (filled ?to)))

  ; Drop the cut pieces of an object from the surface they lie on into a container.
  (:action drop
    :parameters (?obj - thing ?hand - hand ?from - thing ?to - thing)
    :precondition (and (dropObj ?obj) (dropFrom ?from) (dropTo ?to) (free ?hand)
                       (on ?obj ?from) (cut ?obj))
    :effect (and (in ?obj ?to) (not (on ?obj ?from)) (filled ?to)))

  ; Stir the contents of a container with a tool.
  (:action stir
    :parameters (?container - thing ?with - thing)
    :precondition (and (stirObj ?container) (stirWith ?with) (filled ?container))
    :effect (stirred ?container)))
