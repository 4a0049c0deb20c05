; The prototypical problem of the paper (Sec. IV): make a cucumber salad —
; cut the cucumber on the board, put it and the dressing into the bowl, stir.
; It names the objects the recipe expects and how things stand, but no
; affordance facts: those come from ROAR for whatever objects the scene holds.
(define (problem cucumber-salad)
  (:domain salad)
  (:objects cucumber knife board bowl spoon dressing bottle table - thing
            hand - hand)
  (:init (free hand)
         (on cucumber table) (on board table) (on bowl table) (on bottle table)
         (on knife table) (on spoon table)
         (in dressing bottle))
  (:goal (and (cut cucumber) (in dressing bowl) (in cucumber bowl) (stirred bowl))))
